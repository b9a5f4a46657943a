"""A private network namespace for a simulated session: only ``lo``, multicast on it, nothing can leave.

Inside it, python-can's ``udp_multicast`` interface is a kernel-mediated CAN bus between the session's processes
(:mod:`hexaglide_drivers.transport`) and the session's DDS traffic is invisible to every other session on the
machine. :func:`enter_private_network` moves the calling thread (call it first thing, before starting threads or
processes) into a new namespace; everything it starts afterwards inherits it. Needs CAP_SYS_ADMIN (root) or an
unprivileged user namespace; when neither is permitted it says why and the caller falls back to the CAN hub.
"""
from __future__ import annotations

import ctypes
import errno
import os
import shutil
import subprocess

from .transport import only_loopback

CLONE_NEWNET = 0x40000000
LOOPBACK_SETUP = (("link", "set", "lo", "up"), ("link", "set", "lo", "multicast", "on"),
                  ("route", "add", "224.0.0.0/4", "dev", "lo"))


def enter_private_network() -> str:
    """Unshare the network namespace and bring up ``lo`` with multicast; '' on success, else the reason."""
    ip = shutil.which("ip")
    if ip is None:
        return "iproute2 ('ip') is not installed"
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.unshare(CLONE_NEWNET) != 0:
        err = ctypes.get_errno()
        return f"unshare(CLONE_NEWNET) not permitted ({errno.errorcode.get(err, err)}: {os.strerror(err)})"
    for args in LOOPBACK_SETUP:
        r = subprocess.run([ip, *args], capture_output=True, text=True, timeout=10)
        if r.returncode != 0:
            return f"ip {' '.join(args)} failed in the new namespace: {r.stderr.strip()}"
    if not only_loopback():
        return "the new namespace has links other than lo"
    return ""


def join_command(pid: int | None = None, command: str = "bash") -> str:
    """The one-line command that runs ``command`` in the namespace of process ``pid`` (default: this one)."""
    return f"nsenter --net=/proc/{pid or os.getpid()}/ns/net {command}"
