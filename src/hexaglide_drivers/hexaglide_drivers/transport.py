"""CAN transport selection: SocketCAN on the rig, a kernel-mediated multicast bus or the hub in simulation.

Interfaces (``bus.interface`` in config/drives.yaml):

- ``socketcan`` - the rig (``can0``), or ``vcan`` where the kernel has it;
- ``udp_multicast`` - python-can's UDP multicast bus, *only* inside a private network namespace whose single link
  is ``lo`` (the bring-up and the test harness create it, :mod:`hexaglide_drivers.netns`), or one where the group
  is routed to ``lo`` (a test host with a link to another private namespace). Every process in the namespace
  that joins the group sees every frame, as on a CAN bus; the kernel is the hub, no process relays;
- ``remote`` - the python-can-remote websocket hub on 127.0.0.1 (``can_hub``), the fallback where namespaces are
  not permitted;
- ``virtual`` - in-process python-can bus for unit tests.
"""
from __future__ import annotations

import ipaddress
import socket
import subprocess
from typing import Any

import can

from .config import BusConfig

#: receive buffer asked for on a multicast socket: ~10 s of the cycle's frames (the default holds ~250 frames)
UDP_RCVBUF_BYTES = 8 * 1024 * 1024


class TransportError(RuntimeError):
    """The configured CAN transport cannot be opened here; the message says why and what to use instead."""


def only_loopback() -> bool:
    """True when this process's network namespace has no link but ``lo`` (nothing can leave it)."""
    try:
        return [name for _, name in socket.if_nameindex()] == ["lo"]
    except OSError:
        return False


def check_multicast_group(group: str) -> None:
    """The group must be an IPv4 administratively scoped (239/8) or an IPv6 link/site-local multicast address."""
    try:
        addr = ipaddress.ip_address(group)
    except ValueError:
        raise TransportError(f"bus.channel {group!r}: expected a multicast group address such as 239.74.163.2")
    if addr.version == 4 and addr not in ipaddress.ip_network("239.0.0.0/8"):
        raise TransportError(f"bus.channel {group}: expected an administratively scoped group in 239.0.0.0/8")
    if addr.version == 6 and not (addr.is_multicast and (addr.packed[1] & 0x0F) in (2, 5)):
        raise TransportError(f"bus.channel {group}: expected an IPv6 link- or site-local multicast group")


def open_bus(cfg: BusConfig, **extra: Any) -> can.BusABC:
    """Open the python-can bus of ``cfg``; udp_multicast refuses to open outside a loopback-only namespace."""
    kwargs = cfg.can_kwargs()
    kwargs.update(extra)
    if cfg.interface == "udp_multicast":
        check_multicast_group(cfg.channel)
        if not (only_loopback() or routed_to_loopback(cfg.channel)):
            raise TransportError(
                "bus.interface udp_multicast: this process's network namespace has links other than lo "
                f"({', '.join(n for _, n in socket.if_nameindex())}) and the group {cfg.channel} is not routed to "
                "lo; the multicast group could leave the machine. Run inside the session's private namespace "
                "(hil_session creates one) or use socketcan/remote.")
        bus = can.Bus(**kwargs)
        sock = getattr(getattr(bus, "_multicast", None), "_socket", None)
        if sock is not None:
            _grow_receive_buffer(sock)
        return bus
    try:
        return can.Bus(**kwargs)
    except (OSError, can.CanError, ValueError) as e:
        raise TransportError(f"cannot open CAN bus {cfg.describe()}: {e}") from e


def routed_to_loopback(group: str) -> bool:
    """True when the kernel routes ``group`` to ``lo`` in this namespace (``ip route get``)."""
    try:
        out = subprocess.run(["ip", "-o", "route", "get", group], capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return out.returncode == 0 and " dev lo " in f"{out.stdout} "


def _grow_receive_buffer(sock: socket.socket) -> None:
    for opt in (getattr(socket, "SO_RCVBUFFORCE", 33), socket.SO_RCVBUF):
        try:
            sock.setsockopt(socket.SOL_SOCKET, opt, UDP_RCVBUF_BYTES)
            return
        except OSError:
            continue


def drain(bus: can.BusABC, max_frames: int = 4096):
    """Yield every frame already received by ``bus`` without waiting (at most ``max_frames``)."""
    recv = bus.recv
    for _ in range(max_frames):
        msg = recv(0.0)
        if msg is None:
            return
        yield msg
