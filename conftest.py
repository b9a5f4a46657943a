"""Set-up shared by every test directory: the whole test run lives in a private network namespace.

Inside it only ``lo`` exists (multicast on): DDS discovery and the ``udp_multicast`` CAN bus of the multi-process
tests never leave the run, and concurrent runs on the machine never see each other. Where namespaces are not
permitted (not root, no user namespaces) the run stays on the host network: tests then use the CAN hub on
127.0.0.1 and a ROS_DOMAIN_ID of their own (tests/rosproc.py). ``HEXAGLIDE_TEST_NETNS=0`` disables it.
"""
import os

from hexaglide_drivers.netns import enter_private_network

if os.environ.get("HEXAGLIDE_TEST_NETNS", "1") != "0" and "HEXAGLIDE_TEST_NET" not in os.environ:
    _why = enter_private_network()
    os.environ["HEXAGLIDE_TEST_NET"] = "host" if _why else "private"
    os.environ["HEXAGLIDE_TEST_NET_REASON"] = _why


def pytest_report_header(config):
    mode = os.environ.get("HEXAGLIDE_TEST_NET", "host")
    why = os.environ.get("HEXAGLIDE_TEST_NET_REASON", "")
    return f"hexaglide network: {mode}" + (f" ({why})" if why else " namespace (lo only, multicast on)")
