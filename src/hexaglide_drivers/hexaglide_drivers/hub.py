"""`can_hub`: a python-can-remote CAN hub on 127.0.0.1 (a virtual CAN bus shared by processes over websockets).

Equivalent to ``python -m can_remote -i virtual -c <channel> -H 127.0.0.1 -p <port>``; clients connect with
``can.Bus(interface="remote", channel="ws://127.0.0.1:<port>/")`` (config/drives.yaml: bus.interface remote).
It never binds anything but loopback.
"""
from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="can_hub", description=__doc__.splitlines()[0])
    ap.add_argument("--port", type=int, default=54701, help="TCP port on 127.0.0.1 (default 54701)")
    ap.add_argument("--channel", default="hexaglide", help="name of the virtual CAN channel behind the hub")
    ap.add_argument("--host", default="127.0.0.1", help="only loopback addresses are accepted")
    ap.add_argument("--rt-priority", type=int, default=0,
                    help="SCHED_FIFO priority for the hub's threads (0 = normal scheduling; needs CAP_SYS_NICE)")
    args, _ros = ap.parse_known_args(argv)
    if args.host not in ("127.0.0.1", "localhost"):
        ap.error(f"--host {args.host}: the CAN hub binds loopback only (127.0.0.1)")
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    from can_remote.server import RemoteServer

    if args.rt_priority > 0:      # threads created later (one per client) inherit the policy
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.rt_priority))
            print(f"CAN hub runs SCHED_FIFO priority {args.rt_priority}", flush=True)
        except (OSError, AttributeError) as e:
            print(f"CAN hub: SCHED_FIFO not available ({e}), normal scheduling", flush=True)

    server = RemoteServer("127.0.0.1", args.port, interface="virtual", channel=args.channel)
    print(f"CAN hub listening on ws://127.0.0.1:{args.port}/ (virtual channel {args.channel!r})", flush=True)

    def _stop(signum, frame):  # serve_forever must be shut down from another thread
        threading.Thread(target=server.shutdown, daemon=True).start()

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    try:
        server.serve_forever()
    finally:
        server.server_close()
    print("CAN hub stopped", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
