"""A small network of "hosts" for multi-host tests: network namespaces joined by veth pairs on a bridge.

Every host is a network namespace held by a sleeping process of its own (so nothing is mounted and nothing is
left when the holders are killed); a "switch" namespace holds the bridge, and each host hangs off it on a veth
pair with an address in 10.77.0.0/24 that exists only inside the lab. ``cut(host)`` takes the host's switch port
down (a partition), ``restore(host)`` brings it back. Processes join a host with ``host.prefix`` (nsenter), an
in-test rclpy node with ``RosTestNode(netns_pid=host.pid, discovery_range="SUBNET")``. Needs root (the test
run's private namespace already is); everything stays inside namespaces the test made.
"""
from __future__ import annotations

import signal
import subprocess
from dataclasses import dataclass, field

SUBNET = "10.77.0"


def _run(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=20)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {r.stderr.strip()}")


@dataclass
class Host:
    """One network namespace, held by a sleeping process."""

    name: str
    holder: subprocess.Popen = field(repr=False)
    address: str = ""

    @property
    def pid(self) -> int:
        return self.holder.pid

    @property
    def prefix(self) -> list[str]:
        """Command prefix that runs a program in this host's network namespace."""
        return ["nsenter", f"--net=/proc/{self.pid}/ns/net"]

    def ip(self, *args: str) -> None:
        _run([*self.prefix, "ip", *args])


def _new_host(name: str) -> Host:
    holder = subprocess.Popen(["unshare", "--net", "sleep", "infinity"], stdin=subprocess.DEVNULL,
                              start_new_session=True)
    h = Host(name, holder)
    for _ in range(100):                       # the namespace exists once unshare has exec'ed sleep
        try:
            with open(f"/proc/{holder.pid}/cmdline", "rb") as f:
                if f.read().startswith(b"sleep"):
                    break
        except OSError:
            pass
        subprocess.run(["sleep", "0.02"])
    h.ip("link", "set", "lo", "up")
    return h


class NetLab:
    """Hosts on one bridge; ``with NetLab() as lab: rig = lab.add("rig")``."""

    def __init__(self) -> None:
        self.switch = _new_host("switch")
        self.switch.ip("link", "add", "br0", "type", "bridge")
        self.switch.ip("link", "set", "br0", "up")
        self.hosts: dict[str, Host] = {}

    def add(self, name: str) -> Host:
        """A new host on the bridge, address 10.77.0.<n>, multicast (DDS discovery) routed to its link."""
        h = _new_host(name)
        n = len(self.hosts) + 1
        port, link = f"s{n}", f"eth{n}"
        self.switch.ip("link", "add", port, "type", "veth", "peer", "name", link)
        self.switch.ip("link", "set", link, "netns", str(h.pid))
        self.switch.ip("link", "set", port, "master", "br0")
        self.switch.ip("link", "set", port, "up")
        h.address = f"{SUBNET}.{n}"
        h.ip("addr", "add", f"{h.address}/24", "dev", link)
        h.ip("link", "set", link, "up", "multicast", "on")
        h.ip("route", "add", "224.0.0.0/4", "dev", link)
        h.port = port                           # type: ignore[attr-defined]
        self.hosts[name] = h
        return h

    def cut(self, name: str) -> None:
        """Partition: the host's switch port goes down."""
        self.switch.ip("link", "set", self.hosts[name].port, "down")   # type: ignore[attr-defined]

    def restore(self, name: str) -> None:
        self.switch.ip("link", "set", self.hosts[name].port, "up")     # type: ignore[attr-defined]

    def close(self) -> None:
        for h in [*self.hosts.values(), self.switch]:
            if h.holder.poll() is None:
                h.holder.send_signal(signal.SIGKILL)
            h.holder.wait(5)

    def __enter__(self) -> "NetLab":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
