"""CiA 301 / CiA 402 conformance of the installed ``mock_drives``, checked from outside, for both drive profiles.

The client uses only canopen's public API (SDO client, empty object dictionaries) and raw python-can frames on
the test's bus; it imports nothing of hexaglide_drivers (every index, abort code and bit is written again here from
the standards). One mock process per profile serves the whole module; each check starts from an NMT reset of the
node it uses. Fault injection goes through the mock node's public ``inject_fault`` parameter. Checks wait for
events with generous bounds and never assert wall-clock timing. The matrix (check -> result) is in
docs/drivers.md, "Conformance".

``HEXAGLIDE_CONFORMANCE_SRC=<checkout>`` runs the same checks against the mock of another source tree (e.g. a
``git worktree`` of an older commit), for a before / after comparison; ``HEXAGLIDE_CONFORMANCE_OVERRIDES`` replaces
the profile's drives.yaml overrides for it.
"""
from __future__ import annotations

import os
import struct
import sys
import threading
import time
from collections import namedtuple
from typing import Callable, Optional

import can
import canopen
import pytest
from canopen.sdo import SdoAbortedError, SdoCommunicationError

import rosproc
from rosproc import BusSpec, ProcessManager, RosTestNode, params

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]

Frame = namedtuple("Frame", "t id data rtr")

# CiA 402 statusword mask / value of each state
STATES = {"NOT READY TO SWITCH ON": (0x4F, 0x00), "SWITCH ON DISABLED": (0x4F, 0x40),
          "READY TO SWITCH ON": (0x6F, 0x21), "SWITCHED ON": (0x6F, 0x23), "OPERATION ENABLED": (0x6F, 0x27),
          "QUICK STOP ACTIVE": (0x6F, 0x07), "FAULT REACTION ACTIVE": (0x4F, 0x0F), "FAULT": (0x4F, 0x08)}


def state_of(sw: int) -> str:
    for name, (mask, value) in STATES.items():
        if sw & mask == value:
            return name
    return "UNKNOWN"


def open_bus(spec) -> can.BusABC:
    if spec.interface == "udp_multicast":
        return can.Bus(interface="udp_multicast", channel=spec.channel, port=spec.port, fd=False)
    return can.Bus(interface="remote", channel=f"ws://127.0.0.1:{spec.port}/")


class Sniffer:
    """Every frame on the bus with its receive time (monotonic), from a thread of its own."""

    def __init__(self, spec):
        self.bus = open_bus(spec)
        self.frames: list[Frame] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                m = self.bus.recv(0.1)
            except Exception:  # noqa: BLE001
                break
            if m is not None and not m.is_error_frame:
                with self._lock:
                    self.frames.append(Frame(time.monotonic(), m.arbitration_id, bytes(m.data), m.is_remote_frame))

    def mark(self) -> int:
        with self._lock:
            return len(self.frames)

    def since(self, mark: int, pred: Callable[[Frame], bool] = lambda f: True) -> list[Frame]:
        with self._lock:
            return [f for f in self.frames[mark:] if pred(f)]

    def wait(self, mark: int, pred: Callable[[Frame], bool], timeout: float = 5.0, count: int = 1) -> list[Frame]:
        t_end = time.monotonic() + timeout
        while True:
            got = self.since(mark, pred)
            if len(got) >= count or time.monotonic() > t_end:
                return got
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._th.join(2)
        self.bus.shutdown()


class Client:
    """SDO client on every drive node, NMT and raw frames; ``sniff`` sees the whole bus."""

    def __init__(self, spec, node_ids, sdo_timeout: float = 1.5):
        self.spec = spec
        self.net = canopen.Network(open_bus(spec))
        self.net.connect()
        self.nodes = {}
        for nid in node_ids:
            node = canopen.RemoteNode(nid, canopen.ObjectDictionary())
            node.sdo.RESPONSE_TIMEOUT = sdo_timeout
            node.sdo.MAX_RETRIES = 1          # canopen 2.4.1: 0 would retry forever
            self.net.add_node(node)
            self.nodes[nid] = node
        self.raw = open_bus(spec)
        self.sniff = Sniffer(spec)

    def close(self) -> None:
        self.sniff.close()
        self.raw.shutdown()
        self.net.disconnect()

    # ------------------------------------------------------------------ raw frames
    def send(self, can_id: int, data: bytes = b"", rtr: bool = False, dlc: int | None = None) -> None:
        msg = can.Message(arbitration_id=can_id, data=data, is_extended_id=False, is_remote_frame=rtr,
                          dlc=dlc if dlc is not None else len(data))
        self.raw.send(msg)

    def nmt(self, command: int, nid: int) -> None:
        self.send(0x000, bytes([command, nid]))

    def sync(self, cob: int = 0x080) -> None:
        self.send(cob)

    # ------------------------------------------------------------------ SDO
    def read(self, nid: int, index: int, sub: int = 0, fmt: str = "<I") -> int:
        data = self.nodes[nid].sdo.upload(index, sub)
        size = struct.calcsize(fmt)
        return struct.unpack(fmt, data[:size].ljust(size, b"\0"))[0]

    def read_bytes(self, nid: int, index: int, sub: int = 0) -> bytes:
        return self.nodes[nid].sdo.upload(index, sub)

    def write(self, nid: int, index: int, sub: int, value: int, fmt: str = "<I") -> None:
        self.nodes[nid].sdo.download(index, sub, struct.pack(fmt, value))

    def abort_of(self, fn: Callable[[], object]) -> Optional[int]:
        """The SDO abort code ``fn`` ends with, None when it succeeds."""
        try:
            fn()
        except SdoAbortedError as e:
            return e.code
        return None

    def write_abort(self, nid: int, index: int, sub: int, value: int, fmt: str = "<I") -> Optional[int]:
        return self.abort_of(lambda: self.write(nid, index, sub, value, fmt))

    def read_abort(self, nid: int, index: int, sub: int = 0) -> Optional[int]:
        return self.abort_of(lambda: self.read_bytes(nid, index, sub))

    def answers(self, nid: int, timeout: float = 0.4) -> bool:
        """The node answers an SDO upload of 0x1000 (any answer, abort included) within ``timeout``."""
        sdo = self.nodes[nid].sdo
        old = sdo.RESPONSE_TIMEOUT
        sdo.RESPONSE_TIMEOUT = timeout
        try:
            sdo.upload(0x1000, 0)
            return True
        except SdoAbortedError:
            return True
        except SdoCommunicationError:
            return False
        finally:
            sdo.RESPONSE_TIMEOUT = old

    # ------------------------------------------------------------------ CiA 402 over SDO
    def statusword(self, nid: int) -> int:
        return self.read(nid, 0x6041, 0, "<H")

    def state(self, nid: int) -> str:
        return state_of(self.statusword(nid))

    def controlword(self, nid: int, cw: int) -> None:
        self.write(nid, 0x6040, 0, cw, "<H")

    def wait_state(self, nid: int, want: str, timeout: float = 5.0) -> str:
        t_end = time.monotonic() + timeout
        while True:
            s = self.state(nid)
            if s == want or time.monotonic() > t_end:
                return s
            time.sleep(0.01)

    def enable(self, nid: int, mode: int) -> str:
        """SWITCH ON DISABLED -> OPERATION ENABLED in ``mode`` over SDO (controlwords 0x06, 0x07, 0x0F)."""
        self.write(nid, 0x6060, 0, mode, "<b")
        for cw, want in ((0x06, "READY TO SWITCH ON"), (0x07, "SWITCHED ON"), (0x0F, "OPERATION ENABLED")):
            self.controlword(nid, cw)
            self.wait_state(nid, want, 3.0)
        return self.state(nid)

    def reset_node(self, nid: int, timeout: float = 5.0) -> bool:
        """NMT reset node; True when its boot-up message came."""
        mark = self.sniff.mark()
        self.nmt(0x81, nid)
        got = self.sniff.wait(mark, lambda f: f.id == 0x700 + nid and f.data[:1] == b"\0" and not f.rtr, timeout)
        time.sleep(0.02)
        return bool(got)

    def emcys(self, mark: int, nid: int) -> list[tuple[int, int, bytes]]:
        """(code, register, frame) of the EMCYs of ``nid`` since ``mark``."""
        return [(int.from_bytes(f.data[0:2], "little"), f.data[2] if len(f.data) > 2 else -1, f.data)
                for f in self.sniff.since(mark, lambda f: f.id == 0x80 + nid and not f.rtr)]

    def wait_emcy(self, mark: int, nid: int, code: int, timeout: float = 5.0) -> Optional[tuple[int, int, bytes]]:
        got = self.sniff.wait(mark, lambda f: f.id == 0x80 + nid and f.data[0:2] == code.to_bytes(2, "little"),
                              timeout)
        if not got:
            return None
        f = got[0]
        return int.from_bytes(f.data[0:2], "little"), f.data[2], f.data


class SyncSource:
    """SYNC frames every ``period`` from a thread (the client acting as SYNC producer)."""

    def __init__(self, client: Client, period: float = 0.01, cob: int = 0x080):
        self.client, self.period, self.cob = client, period, cob
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        nxt = time.monotonic()
        while not self._stop.is_set():
            self.client.sync(self.cob)
            nxt += self.period
            self._stop.wait(max(0.0, nxt - time.monotonic()))

    def __enter__(self) -> "SyncSource":
        self._th.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._th.join(2)


class HeartbeatSource:
    """Heartbeats of a pretend node ``nid`` every ``period`` until stopped."""

    def __init__(self, client: Client, nid: int, period: float = 0.1):
        self.client, self.nid, self.period = client, nid, period
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.client.send(0x700 + self.nid, bytes([0x05]))
            self._stop.wait(self.period)

    def start(self) -> "HeartbeatSource":
        self._th.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._th.join(2)


# ================================================================================================================
# profiles and the mock process
# ================================================================================================================
SOD, READY, SWITCHED_ON, OE = "SWITCH ON DISABLED", "READY TO SWITCH ON", "SWITCHED ON", "OPERATION ENABLED"
QSA, FRA, FAULT = "QUICK STOP ACTIVE", "FAULT REACTION ACTIVE", "FAULT"
ABORT_INVALID_VALUE, ABORT_NO_OBJECT, ABORT_NO_SUB = 0x06090030, 0x06020000, 0x06090011
ABORT_NOT_MAPPABLE, ABORT_PDO_LENGTH, ABORT_READ_ONLY = 0x06040041, 0x06040042, 0x06010002
ABORT_VALUE_RANGE = (0x06090030, 0x06090031, 0x06090032)
NODES = (1, 2, 3, 4, 5, 6)

Profile = namedtuple("Profile", "name overrides modes cyclic heartbeat consumer qso sync_cob_rw n_rpdo n_tpdo "
                                "capacity has_60c2 has_607a fault_reactions")
PROFILES = {
    "hexaglide_drive": Profile(
        "hexaglide_drive", "{mock: {sync_timeout: 0.001, mechanism: rigid}}", (6, 7, 8), 8, True, True,
        tuple(range(9)), True, 4, 4, 8, True, True, tuple(range(5))),
    "ip_user_units": Profile(
        "ip_user_units", "{drives: {eds: drive_profiles/ip_user_units.eds}, cycle: {mode: ip}, "
        "pdo: {rpdo: [[ip_data, controlword]], tpdo: [[position_actual, statusword]]}, "
        "mock: {sync_timeout: 0.001, mechanism: rigid}}", (6, 7), 7, False, False, (0, 1, 2), False, 2, 2, 4,
        False, False, (0, 1, 2)),
}


class Rig:
    """The mock process of one profile and the client on its bus."""

    def __init__(self, profile: Profile, mgr: ProcessManager, spec: BusSpec):
        self.p = profile
        self.mgr = mgr
        self.spec = spec
        over = f'"{os.environ.get("HEXAGLIDE_CONFORMANCE_OVERRIDES") or profile.overrides}"'
        ros = params(**spec.mock_params()) + ["-p", f"overrides:={over}"]
        src = os.environ.get("HEXAGLIDE_CONFORMANCE_SRC")
        if src:      # the mock of another checkout (before / after comparisons)
            env = {"PYTHONPATH": os.pathsep.join([f"{src}/src/hexaglide_drivers", f"{src}/src/hexaglide_kinematics",
                                                  mgr.env.get("PYTHONPATH", "")])}
            self.mock = mgr.start_cmd([sys.executable, "-m", "hexaglide_drivers.mock_node", "--ros-args", *ros],
                                      name="mock_drives", env=env)
        else:
            self.mock = mgr.start("hexaglide_drivers", "mock_drives", ros_args=ros)
        self.mock.wait_for_log(r"mock drives up", timeout=90)
        self.c = Client(spec, NODES)
        t_end = time.monotonic() + 60
        while not all(self.c.answers(n) for n in NODES):     # the firmware process serves the bus
            assert time.monotonic() < t_end and self.mock.alive(), self.mock.log_tail()
        self.ros: Optional[RosTestNode] = None

    def inject(self, text: str) -> None:
        """The mock node's ``inject_fault`` parameter (its public fault-injection interface)."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters
        if self.ros is None:
            self.ros = RosTestNode("conformance_probe").__enter__()
        req = SetParameters.Request()
        req.parameters = [Parameter(name="inject_fault", value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=text))]
        resp = self.ros.call_service(SetParameters, "/hexaglide/mock_drives/set_parameters", req, timeout=30)
        assert resp.results[0].successful, resp.results[0].reason

    def close(self) -> None:
        if self.ros is not None:
            self.ros.__exit__(None, None, None)
        self.c.close()


@pytest.fixture(scope="module", params=list(PROFILES))
def rig(request, tmp_path_factory):
    dom = rosproc.allocate_domain()
    try:
        with rosproc.use_domain(dom):
            mgr = ProcessManager(rosproc.ros_env(dom), tmp_path_factory.mktemp(f"conformance_{request.param}"))
            try:
                if rosproc.private_network():
                    spec = BusSpec("udp_multicast", BusSpec.GROUP, rosproc.udp_port())
                else:
                    hub = mgr.start_can_hub()
                    spec = BusSpec("remote", hub.channel, hub.port)
                r = Rig(PROFILES[request.param], mgr, spec)
                try:
                    yield r
                finally:
                    r.close()
            finally:
                mgr.stop_all()
    finally:
        rosproc.release_domain(dom)


@pytest.fixture
def c(rig):
    """The client, with node 1 freshly reset (its boot-up seen)."""
    assert rig.c.reset_node(1), "no boot-up of node 1 after NMT reset node"
    return rig.c


def need(cond: bool, why: str) -> None:
    if not cond:
        pytest.skip(why)


def configure_pdo(c: Client, nid: int, rx: bool, n: int, entries: list[tuple[int, int, int]], trans: int,
                  cob: Optional[int] = None) -> None:
    """The CiA 301 procedure: disable, transmission type, mapping off, entries, mapping on, enable."""
    comm = (0x1400 if rx else 0x1800) + n
    cob = cob if cob is not None else ((0x200 if rx else 0x180) + 0x100 * n + nid)
    c.write(nid, comm, 1, cob | 0x80000000)
    c.write(nid, comm, 2, trans, "<B")
    c.write(nid, comm + 0x200, 0, 0, "<B")
    for s, (index, sub, bits) in enumerate(entries, 1):
        c.write(nid, comm + 0x200, s, index << 16 | sub << 8 | bits)
    c.write(nid, comm + 0x200, 0, len(entries), "<B")
    c.write(nid, comm, 1, cob)


def disable_pdo(c: Client, nid: int, rx: bool, n: int) -> None:
    comm = (0x1400 if rx else 0x1800) + n
    c.write(nid, comm, 1, c.read(nid, comm, 1) | 0x80000000)


def disable_all_pdos(c: Client, nid: int, p: Profile) -> None:
    for n in range(p.n_rpdo):
        disable_pdo(c, nid, True, n)
    for n in range(p.n_tpdo):
        disable_pdo(c, nid, False, n)


def cyclic_target(p: Profile) -> tuple[int, int, int]:
    return (0x607A, 0, 32) if p.has_607a else (0x60C1, 1, 32)


def _three_syncs(c: Client, settle: float = 0.1) -> int:
    """Three SYNCs 30 ms apart (and a settling pause); returns the sniffer mark from before the first."""
    mark = c.sniff.mark()
    for _ in range(3):
        c.sync()
        time.sleep(0.03)
    time.sleep(settle)
    return mark


def tpdos(c: Client, mark: int, nid: int, n: int = 0) -> list[Frame]:
    return c.sniff.since(mark, lambda f: f.id == 0x180 + 0x100 * n + nid and not f.rtr)


# ================================================================================================================
# SDO and the object dictionary
# ================================================================================================================
def test_sdo_device_type_is_cia402(c):
    assert c.read(1, 0x1000) & 0xFFFF == 402


def test_sdo_identity_readable(c):
    assert c.read(1, 0x1018, 0, "<B") >= 4
    assert all(c.read_abort(1, 0x1018, s) is None for s in (1, 2, 3, 4))


def test_sdo_serial_numbers_unique_per_node(rig):
    serials = [rig.c.read(n, 0x1018, 4) for n in NODES]
    assert len(set(serials)) == len(NODES) and 0 not in serials, serials


def test_sdo_missing_object_aborts(c):
    assert c.read_abort(1, 0x2FFF) == ABORT_NO_OBJECT


def test_sdo_missing_subindex_aborts(c):
    assert c.read_abort(1, 0x1018, 0x20) == ABORT_NO_SUB


def test_sdo_subindex_of_a_variable_aborts_on_read(c):
    assert c.read_abort(1, 0x6041, 1) == ABORT_NO_SUB


def test_sdo_subindex_of_a_variable_aborts_on_write(c):
    assert c.write_abort(1, 0x6040, 1, 6, "<H") == ABORT_NO_SUB


def test_sdo_write_read_only_device_type(c):
    assert c.write_abort(1, 0x1000, 0, 0x1234) == ABORT_READ_ONLY


def test_sdo_write_read_only_statusword(c):
    assert c.write_abort(1, 0x6041, 0, 0, "<H") == ABORT_READ_ONLY


def test_sdo_write_wrong_length(c):
    assert c.write_abort(1, 0x6040, 0, 6, "<I") in (0x06070010, 0x06070012)


def test_sdo_unknown_command_specifier(c):
    mark = c.sniff.mark()
    c.send(0x601, bytes([0xE0, 0x00, 0x10, 0, 0, 0, 0, 0]))
    got = c.sniff.wait(mark, lambda f: f.id == 0x581)
    assert got and got[0].data[0] == 0x80 and int.from_bytes(got[0].data[4:8], "little") == 0x05040001


def test_sdo_segmented_upload_of_the_device_name(c):
    name = c.read_bytes(1, 0x1008).rstrip(b"\0").decode()
    assert len(name) > 4, name


def test_sdo_error_register_and_error_code_zero_after_reset(c):
    assert c.read(1, 0x1001, 0, "<B") == 0 and c.read(1, 0x603F, 0, "<H") == 0


def test_sdo_unsupported_mode_refused(c):
    assert c.write_abort(1, 0x6060, 0, 1, "<b") == ABORT_INVALID_VALUE       # profile position: not offered


def test_sdo_mode_display_follows_mode(rig, c):
    for mode in rig.p.modes:
        c.write(1, 0x6060, 0, mode, "<b")
        assert c.read(1, 0x6061, 0, "<b") == mode


def test_sdo_supported_modes(rig, c):
    bits = c.read(1, 0x6502)
    assert all(bits >> (m - 1) & 1 for m in rig.p.modes)
    assert not bits & 1                                                   # no profile position


def test_sdo_unsupported_homing_method_refused(c):
    assert c.write_abort(1, 0x6098, 0, 1, "<b") == ABORT_INVALID_VALUE


def test_sdo_quick_stop_option_out_of_range(c):
    assert c.write_abort(1, 0x605A, 0, 9, "<h") in ABORT_VALUE_RANGE


def test_sdo_fault_reaction_option_out_of_range(c):
    assert c.write_abort(1, 0x605E, 0, 5, "<h") in ABORT_VALUE_RANGE


def test_sdo_abort_connection_option_out_of_range(c):
    assert c.write_abort(1, 0x6007, 0, 4, "<h") in ABORT_VALUE_RANGE


def test_sdo_heartbeat_or_guard_time_read_back(rig, c):
    index, fmt = (0x1017, "<H") if rig.p.heartbeat else (0x100C, "<H")
    c.write(1, index, 0, 1234, fmt)
    assert c.read(1, index, 0, fmt) == 1234


def test_sdo_consumer_heartbeat_twice_for_one_node_refused(rig, c):
    need(rig.p.consumer, "no heartbeat consumer in this profile")
    c.write(1, 0x1016, 1, 0x7E << 16 | 500)
    assert c.write_abort(1, 0x1016, 2, 0x7E << 16 | 700) == 0x06040043


def test_sdo_sync_cob_producer_bit_refused(rig, c):
    code = c.write_abort(1, 0x1005, 0, 0x40000080)
    assert code == (ABORT_INVALID_VALUE if rig.p.sync_cob_rw else ABORT_READ_ONLY)


def test_sdo_sync_cob_29bit_refused(rig, c):
    code = c.write_abort(1, 0x1005, 0, 0x20000080)
    assert code == (ABORT_INVALID_VALUE if rig.p.sync_cob_rw else ABORT_READ_ONLY)


def test_sdo_comm_cycle_period_read_back(c):
    c.write(1, 0x1006, 0, 4000)
    assert c.read(1, 0x1006) == 4000


def test_nmt_reset_node_restores_application_objects(c):
    default = c.read(1, 0x6065)
    c.write(1, 0x6065, 0, default + 123)
    assert c.reset_node(1)
    assert c.read(1, 0x6065) == default


def test_nmt_reset_communication_keeps_application_objects(rig, c):
    default = c.read(1, 0x6065)
    c.write(1, 0x6065, 0, default + 77)
    c.write(1, 0x1006, 0, 5000)
    mark = c.sniff.mark()
    c.nmt(0x82, 1)
    assert c.sniff.wait(mark, lambda f: f.id == 0x701 and f.data[:1] == b"\0")
    assert c.read(1, 0x6065) == default + 77 and c.read(1, 0x1006) == 0


# ================================================================================================================
# PDO configuration (CiA 301 validation at write time)
# ================================================================================================================
def test_pdo_comm_sub0_read_only(c):
    assert c.write_abort(1, 0x1400, 0, 5, "<B") == ABORT_READ_ONLY


def test_pdo_tpdo1_default_cob_id(c):
    assert c.read(1, 0x1800, 1) & 0x7FF == 0x181


def test_pdo_tpdo2_default_disabled(c):
    assert c.read(1, 0x1801, 1) & 0x80000000


def test_pdo_channel_count(rig, c):
    p = rig.p
    assert c.read_abort(1, 0x1400 + p.n_rpdo - 1, 1) is None and c.read_abort(1, 0x1400 + p.n_rpdo, 1) == ABORT_NO_OBJECT
    assert c.read_abort(1, 0x1800 + p.n_tpdo - 1, 1) is None and c.read_abort(1, 0x1800 + p.n_tpdo, 1) == ABORT_NO_OBJECT


def test_pdo_change_cob_id_of_valid_tpdo_refused(c):
    assert c.write_abort(1, 0x1800, 1, 0x1A1) == ABORT_INVALID_VALUE


def test_pdo_change_cob_id_of_valid_rpdo_refused(c):
    assert c.write_abort(1, 0x1400, 1, 0x2A1) == ABORT_INVALID_VALUE


def test_pdo_disable_change_enable_cob_id(c):
    c.write(1, 0x1800, 1, 0x80000181)
    c.write(1, 0x1800, 1, 0x800001A1)
    c.write(1, 0x1800, 1, 0x1A1)
    assert c.read(1, 0x1800, 1) & 0x800007FF == 0x1A1


def test_pdo_29bit_cob_id_refused(c):
    c.write(1, 0x1801, 1, c.read(1, 0x1801, 1) | 0x80000000)
    assert c.write_abort(1, 0x1801, 1, 0xA0000281) == ABORT_INVALID_VALUE


def test_pdo_cob_id_bits_11_to_28_refused(c):
    assert c.write_abort(1, 0x1801, 1, 0x00010281) == ABORT_INVALID_VALUE


def test_pdo_restricted_cob_id_refused(c):
    c.write(1, 0x1800, 1, 0x80000181)
    assert c.write_abort(1, 0x1800, 1, 0x701) == ABORT_INVALID_VALUE


@pytest.mark.parametrize("trans", [241, 251, 252, 253])
def test_pdo_tpdo_reserved_or_rtr_transmission_type_refused(c, trans):
    assert c.write_abort(1, 0x1800, 2, trans, "<B") == ABORT_INVALID_VALUE


@pytest.mark.parametrize("trans", [241, 252, 253])
def test_pdo_rpdo_reserved_transmission_type_refused(c, trans):
    assert c.write_abort(1, 0x1400, 2, trans, "<B") == ABORT_INVALID_VALUE


def test_pdo_valid_transmission_types_accepted(c):
    for trans in (0, 1, 240, 254, 255):
        c.write(1, 0x1800, 2, trans, "<B")
        c.write(1, 0x1400, 2, trans, "<B")
        assert c.read(1, 0x1800, 2, "<B") == trans


def test_pdo_mapping_entry_while_valid_refused(c):
    assert c.read(1, 0x1800, 1) & 0x80000000 == 0
    assert c.write_abort(1, 0x1A00, 1, 0x60410010) == ABORT_INVALID_VALUE


def test_pdo_mapping_count_while_valid_refused(c):
    assert c.write_abort(1, 0x1A00, 0, 1, "<B") == ABORT_INVALID_VALUE


def test_pdo_mapping_entry_while_count_nonzero_refused(c):
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 1)
    disable_pdo(c, 1, False, 0)
    assert c.write_abort(1, 0x1A00, 1, 0x60640020) == ABORT_INVALID_VALUE


def _map_entry_abort(c, rx: bool, entry: int) -> Optional[int]:
    comm = 0x1400 if rx else 0x1800
    disable_pdo(c, 1, rx, 0)
    c.write(1, comm + 0x200, 0, 0, "<B")
    return c.write_abort(1, comm + 0x200, 1, entry)


def test_pdo_map_non_mappable_object_refused(c):
    assert _map_entry_abort(c, False, 0x10000020) == ABORT_NOT_MAPPABLE


def test_pdo_map_missing_object_refused(c):
    assert _map_entry_abort(c, False, 0x2FFF0020) == ABORT_NO_OBJECT


def test_pdo_map_missing_subindex_refused(c):
    assert _map_entry_abort(c, False, 0x607D0720) == ABORT_NO_SUB


def test_pdo_map_read_only_object_into_rpdo_refused(c):
    assert _map_entry_abort(c, True, 0x60410010) == ABORT_NOT_MAPPABLE


def test_pdo_map_partial_length_refused(c):
    assert _map_entry_abort(c, False, 0x60410008) == ABORT_NOT_MAPPABLE


def test_pdo_map_count_over_capacity_refused(rig, c):
    disable_pdo(c, 1, False, 0)
    c.write(1, 0x1A00, 0, 0, "<B")
    assert c.write_abort(1, 0x1A00, 0, rig.p.capacity + 1, "<B") == ABORT_PDO_LENGTH


def test_pdo_map_more_than_64_bits_refused(c):
    disable_pdo(c, 1, False, 0)
    c.write(1, 0x1A00, 0, 0, "<B")
    for s, e in enumerate((0x60640020, 0x606C0020, 0x60F40020), 1):
        c.write(1, 0x1A00, s, e)
    assert c.write_abort(1, 0x1A00, 0, 3, "<B") == ABORT_PDO_LENGTH


def test_pdo_map_zero_entry_within_count_refused(c):
    disable_pdo(c, 1, False, 0)
    c.write(1, 0x1A00, 0, 0, "<B")
    c.write(1, 0x1A00, 1, 0x60410010)
    c.write(1, 0x1A00, 2, 0)
    assert c.write_abort(1, 0x1A00, 0, 2, "<B") == ABORT_NOT_MAPPABLE


def test_pdo_map_good_mapping_read_back(c):
    configure_pdo(c, 1, False, 0, [(0x6064, 0, 32), (0x6041, 0, 16)], 1)
    assert [c.read(1, 0x1A00, s) for s in (1, 2)] == [0x60640020, 0x60410010] and c.read(1, 0x1A00, 0, "<B") == 2


def test_pdo_map_dummy_entry_in_rpdo(c):
    configure_pdo(c, 1, True, 0, [(0x0005, 0, 8), (0x6040, 0, 16)], 255)
    assert c.read(1, 0x1600, 1) == 0x00050008


def test_pdo_inhibit_time_while_valid_refused(c):
    assert c.write_abort(1, 0x1800, 3, 10, "<H") == ABORT_INVALID_VALUE


def test_pdo_inhibit_time_while_invalid_accepted(c):
    disable_pdo(c, 1, False, 0)
    c.write(1, 0x1800, 3, 10, "<H")
    assert c.read(1, 0x1800, 3, "<H") == 10


def test_pdo_sync_start_value_while_valid_refused(rig, c):
    need(rig.p.name == "hexaglide_drive", "no SYNC start value in this profile")
    assert c.write_abort(1, 0x1800, 6, 2, "<B") == ABORT_INVALID_VALUE


def test_pdo_event_timer_while_valid_accepted(c):
    c.write(1, 0x1800, 5, 100, "<H")
    assert c.read(1, 0x1800, 5, "<H") == 100


# ================================================================================================================
# PDO behaviour (OPERATIONAL)
# ================================================================================================================
def _start(c, nid: int = 1) -> None:
    mark = c.sniff.mark()
    c.nmt(0x01, nid)
    time.sleep(0.05)
    return mark


def test_pdo_tpdo_every_sync(c):
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 1)
    _start(c)
    mark = _three_syncs(c, settle=0.0)
    got = c.sniff.wait(mark, lambda f: f.id == 0x181, count=3)
    assert len(got) == 3 and all(len(f.data) == 2 for f in got)


def test_pdo_tpdo_every_second_sync(c):
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 2)
    _start(c)
    mark = c.sniff.mark()
    for _ in range(6):
        c.sync()
        time.sleep(0.03)
    time.sleep(0.1)
    assert len(tpdos(c, mark, 1)) == 3


def test_pdo_tpdo_acyclic_synchronous_on_change(c):
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 0)
    _start(c)
    c.sync()
    time.sleep(0.05)
    mark = _three_syncs(c, settle=0.0)
    assert not tpdos(c, mark, 1)                    # nothing changed: nothing sent
    c.controlword(1, 0x06)
    time.sleep(0.05)
    assert not tpdos(c, mark, 1)                    # changed, but only at the next SYNC
    c.sync()
    got = c.sniff.wait(mark, lambda f: f.id == 0x181)
    assert got and state_of(int.from_bytes(got[0].data, "little")) == READY


def test_pdo_tpdo_event_on_change(c):
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 255)
    _start(c)
    time.sleep(0.1)
    mark = c.sniff.mark()
    c.controlword(1, 0x06)
    got = c.sniff.wait(mark, lambda f: f.id == 0x181)
    assert got and state_of(int.from_bytes(got[-1].data, "little")) == READY


def test_pdo_tpdo_event_timer(c):
    disable_pdo(c, 1, False, 0)
    c.write(1, 0x1800, 5, 50, "<H")
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 254)
    _start(c)
    mark = c.sniff.mark()
    assert len(c.sniff.wait(mark, lambda f: f.id == 0x181, timeout=5, count=4)) >= 4


def test_pdo_tpdo_length_and_content(c):
    configure_pdo(c, 1, False, 0, [(0x6064, 0, 32), (0x6041, 0, 16)], 1)
    _start(c)
    mark = c.sniff.mark()
    c.sync()
    got = c.sniff.wait(mark, lambda f: f.id == 0x181)
    assert got and len(got[0].data) == 6
    pos, sw = struct.unpack("<iH", got[0].data)
    assert sw == c.statusword(1) and abs(pos - c.read(1, 0x6064, 0, "<i")) < 1000


def test_pdo_disabled_tpdo_silent(c):
    disable_pdo(c, 1, False, 0)
    _start(c)
    mark = _three_syncs(c)
    assert not tpdos(c, mark, 1)


def test_pdo_remapped_tpdo_takes_effect(c):
    configure_pdo(c, 1, False, 0, [(0x6064, 0, 32)], 1)
    _start(c)
    mark = c.sniff.mark()
    c.sync()
    got = c.sniff.wait(mark, lambda f: f.id == 0x181)
    assert got and len(got[0].data) == 4


def test_pdo_synchronous_rpdo_acts_at_the_next_sync(c):
    configure_pdo(c, 1, True, 0, [(0x6040, 0, 16)], 1)
    _start(c)
    c.send(0x201, struct.pack("<H", 0x06))
    time.sleep(0.15)
    assert c.state(1) == SOD
    c.sync()
    assert c.wait_state(1, READY) == READY


@pytest.mark.parametrize("trans", [254, 255])
def test_pdo_asynchronous_rpdo_acts_on_reception(c, trans):
    configure_pdo(c, 1, True, 0, [(0x6040, 0, 16)], trans)
    _start(c)
    c.send(0x201, struct.pack("<H", 0x06))
    assert c.wait_state(1, READY) == READY


def test_pdo_short_rpdo_ignored_with_emcy_8210(c):
    configure_pdo(c, 1, True, 0, [(0x6040, 0, 16), (0x6060, 0, 8)], 255)
    _start(c)
    mark = c.sniff.mark()
    c.send(0x201, struct.pack("<H", 0x06))
    e = c.wait_emcy(mark, 1, 0x8210)
    assert e is not None and e[1] & 0x11 == 0x11
    assert c.state(1) == SOD


def test_pdo_long_rpdo_emcy_8220(c):
    configure_pdo(c, 1, True, 0, [(0x6040, 0, 16)], 255)
    _start(c)
    mark = c.sniff.mark()
    c.send(0x201, struct.pack("<HH", 0x06, 0))
    assert c.wait_emcy(mark, 1, 0x8220) is not None


def test_pdo_length_error_cleared_by_a_correct_rpdo(c):
    configure_pdo(c, 1, True, 0, [(0x6040, 0, 16)], 255)
    _start(c)
    mark = c.sniff.mark()
    c.send(0x201, b"\x06")
    assert c.wait_emcy(mark, 1, 0x8210) is not None
    mark = c.sniff.mark()
    c.send(0x201, struct.pack("<H", 0x06))
    e = c.wait_emcy(mark, 1, 0x0000)
    assert e is not None and e[1] == 0 and c.read(1, 0x1001, 0, "<B") == 0


def test_pdo_none_in_pre_operational(c):
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 1)
    configure_pdo(c, 1, True, 0, [(0x6040, 0, 16)], 255)
    mark = _three_syncs(c, settle=0.0)
    c.send(0x201, struct.pack("<H", 0x06))
    time.sleep(0.15)
    assert not tpdos(c, mark, 1) and c.state(1) == SOD


def test_pdo_sync_cob_id_change(rig, c):
    need(rig.p.sync_cob_rw, "fixed SYNC COB-ID in this profile")
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 1)
    c.write(1, 0x1005, 0, 0x0A0)
    _start(c)
    mark = c.sniff.mark()
    c.sync(0x080)
    time.sleep(0.15)
    assert not tpdos(c, mark, 1)
    c.sync(0x0A0)
    assert c.sniff.wait(mark, lambda f: f.id == 0x181)


def test_pdo_refused_mapping_never_stops_the_other_drives(rig):
    c = rig.c
    for nid in NODES:
        assert c.reset_node(nid)
    for nid in NODES:
        configure_pdo(c, nid, False, 0, [(0x6064, 0, 32), (0x6041, 0, 16)], 1)
    disable_pdo(c, 4, False, 0)
    c.write(4, 0x1A00, 0, 0, "<B")
    assert c.write_abort(4, 0x1A00, 1, 0x60410008) == ABORT_NOT_MAPPABLE     # 8 bits of the 16-bit statusword
    configure_pdo(c, 4, False, 0, [(0x6064, 0, 32), (0x6041, 0, 16)], 1)
    mark = c.sniff.mark()
    c.nmt(0x01, 0)
    time.sleep(0.05)
    c.sync()
    got = c.sniff.wait(mark, lambda f: 0x181 <= f.id <= 0x186, count=6)
    assert sorted({f.id for f in got}) == [0x180 + n for n in NODES]
    assert all(len(f.data) == 6 for f in got)
    for nid in NODES:
        assert c.reset_node(nid)


# ================================================================================================================
# NMT and error control
# ================================================================================================================
def test_nmt_boot_up_on_reset_node(rig):
    assert rig.c.reset_node(2)


def test_nmt_boot_up_on_reset_communication(c):
    mark = c.sniff.mark()
    c.nmt(0x82, 1)
    assert c.sniff.wait(mark, lambda f: f.id == 0x701 and f.data == b"\0")


def _nmt_state(c, rig) -> Optional[int]:
    """The node's NMT state from a heartbeat, or from a node guarding answer."""
    if rig.p.heartbeat:
        mark = c.sniff.mark()
        got = c.sniff.wait(mark, lambda f: f.id == 0x701 and len(f.data) == 1 and not f.rtr, timeout=3)
        return got[0].data[0] & 0x7F if got else None
    mark = c.sniff.mark()
    c.send(0x701, rtr=True, dlc=1)
    got = c.sniff.wait(mark, lambda f: f.id == 0x701 and len(f.data) == 1 and not f.rtr, timeout=3)
    return got[0].data[0] & 0x7F if got else None


def test_nmt_pre_operational_after_boot(rig, c):
    if rig.p.heartbeat:
        c.write(1, 0x1017, 0, 100, "<H")
    assert _nmt_state(c, rig) == 0x7F


def test_nmt_operational_after_start(rig, c):
    if rig.p.heartbeat:
        c.write(1, 0x1017, 0, 100, "<H")
    c.nmt(0x01, 1)
    time.sleep(0.05)
    assert _nmt_state(c, rig) == 0x05


def test_nmt_stopped_after_stop(rig, c):
    if rig.p.heartbeat:
        c.write(1, 0x1017, 0, 100, "<H")
    c.nmt(0x02, 1)
    time.sleep(0.05)
    assert _nmt_state(c, rig) == 0x04


def test_nmt_stopped_no_sdo(c):
    c.nmt(0x02, 1)
    time.sleep(0.05)
    assert not c.answers(1)
    c.nmt(0x80, 1)
    time.sleep(0.05)
    assert c.answers(1)


def test_nmt_stopped_no_tpdo(c):
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 1)
    c.nmt(0x01, 1)
    time.sleep(0.05)
    c.nmt(0x02, 1)
    time.sleep(0.05)
    mark = _three_syncs(c)
    assert not tpdos(c, mark, 1)


def test_nmt_stopped_rpdo_ignored(c):
    configure_pdo(c, 1, True, 0, [(0x6040, 0, 16)], 255)
    c.nmt(0x01, 1)
    time.sleep(0.05)
    c.nmt(0x02, 1)
    time.sleep(0.05)
    c.send(0x201, struct.pack("<H", 0x06))
    time.sleep(0.15)
    c.nmt(0x80, 1)
    time.sleep(0.05)
    assert c.state(1) == SOD


def test_nmt_stopped_no_emcy(rig, c):
    if rig.p.heartbeat:
        c.write(1, 0x1017, 0, 0, "<H")
    c.write(1, 0x100C, 0, 100, "<H")
    c.write(1, 0x100D, 0, 3, "<B")
    c.send(0x701, rtr=True, dlc=1)
    mark = c.sniff.mark()
    c.nmt(0x02, 1)                                  # life guarding expires in STOPPED: no EMCY may leave
    time.sleep(1.0)
    assert not c.emcys(mark, 1)
    c.nmt(0x80, 1)
    time.sleep(0.05)
    assert c.read(1, 0x1001, 0, "<B") & 0x11 == 0x11   # the error is known, only its EMCY was held back


def test_nmt_single_heartbeat_period_after_0x1017_write(rig, c):
    need(rig.p.heartbeat, "no heartbeat producer in this profile")
    mark = c.sniff.mark()
    c.write(1, 0x1017, 0, 200, "<H")
    time.sleep(1.3)
    t = [f.t for f in c.sniff.since(mark, lambda f: f.id == 0x701 and not f.rtr)]
    assert len(t) >= 3
    gaps = [b - a for a, b in zip(t, t[1:])]
    assert min(gaps) > 0.25 * 0.2, gaps                  # no double heartbeat


def test_nmt_node_guarding_answers_with_toggle(rig, c):
    if rig.p.heartbeat:
        c.write(1, 0x1017, 0, 0, "<H")                    # node guarding only without heartbeat
    answers = []
    for _ in range(4):
        mark = c.sniff.mark()
        c.send(0x701, rtr=True, dlc=1)
        got = c.sniff.wait(mark, lambda f: f.id == 0x701 and not f.rtr, timeout=3)
        assert got, "no node guarding answer"
        answers.append(got[0].data[0])
    assert [a & 0x7F for a in answers] == [0x7F] * 4
    assert [a & 0x80 for a in answers] == [0, 0x80, 0, 0x80]


def test_nmt_node_guarding_toggle_reset_by_reset_communication(rig, c):
    if rig.p.heartbeat:
        c.write(1, 0x1017, 0, 0, "<H")
    mark = c.sniff.mark()
    c.send(0x701, rtr=True, dlc=1)
    assert c.sniff.wait(mark, lambda f: f.id == 0x701 and not f.rtr, timeout=3)
    mark = c.sniff.mark()
    c.nmt(0x82, 1)
    assert c.sniff.wait(mark, lambda f: f.id == 0x701 and f.data == b"\0")
    mark = c.sniff.mark()
    c.send(0x701, rtr=True, dlc=1)
    got = c.sniff.wait(mark, lambda f: f.id == 0x701 and not f.rtr, timeout=3)
    assert got and got[0].data[0] & 0x80 == 0


def _guard_then_stop(c, nid: int = 1, guard_ms: int = 100, factor: int = 3) -> int:
    c.write(nid, 0x100C, 0, guard_ms, "<H")
    c.write(nid, 0x100D, 0, factor, "<B")
    for _ in range(3):
        c.send(0x700 + nid, rtr=True, dlc=1)
        time.sleep(guard_ms / 1000)
    return c.sniff.mark()


def test_nmt_life_guarding_emcy(rig, c):
    if rig.p.heartbeat:
        c.write(1, 0x1017, 0, 0, "<H")
    mark = _guard_then_stop(c)
    e = c.wait_emcy(mark, 1, 0x8130)
    assert e is not None and e[1] & 0x11 == 0x11
    assert c.read(1, 0x1001, 0, "<B") == e[1]


def test_nmt_life_guarding_recovers_with_error_reset(rig, c):
    if rig.p.heartbeat:
        c.write(1, 0x1017, 0, 0, "<H")
    mark = _guard_then_stop(c)
    assert c.wait_emcy(mark, 1, 0x8130) is not None
    mark = c.sniff.mark()
    c.send(0x701, rtr=True, dlc=1)
    e = c.wait_emcy(mark, 1, 0x0000)
    assert e is not None and e[1] == 0


def test_nmt_heartbeat_consumer_any_node_id(rig, c):
    need(rig.p.consumer, "no heartbeat consumer in this profile")
    c.write(1, 0x1016, 1, 0x7E << 16 | 300)
    hb = HeartbeatSource(c, 0x7E, 0.05).start()
    time.sleep(0.4)
    mark = c.sniff.mark()
    hb.stop()
    e = c.wait_emcy(mark, 1, 0x8130)
    assert e is not None and e[1] & 0x11 == 0x11 and c.read(1, 0x1001, 0, "<B") == e[1]


def test_nmt_heartbeat_consumer_quiet_while_heartbeats_come(rig, c):
    need(rig.p.consumer, "no heartbeat consumer in this profile")
    c.write(1, 0x1016, 1, 0x7E << 16 | 1500)
    mark = c.sniff.mark()
    hb = HeartbeatSource(c, 0x7E, 0.1).start()
    time.sleep(2.0)
    hb.stop()
    assert not [e for e in c.emcys(mark, 1) if e[0] == 0x8130]


def test_nmt_heartbeat_consumer_armed_by_the_first_heartbeat(rig, c):
    need(rig.p.consumer, "no heartbeat consumer in this profile")
    mark = c.sniff.mark()
    c.write(1, 0x1016, 1, 0x7D << 16 | 100)              # node 0x7D never beats
    time.sleep(0.6)
    assert not c.emcys(mark, 1)


def test_nmt_heartbeat_consumer_recovers_with_error_reset(rig, c):
    need(rig.p.consumer, "no heartbeat consumer in this profile")
    c.write(1, 0x1016, 2, 0x7C << 16 | 300)
    c.write(1, 0x6007, 0, 0, "<h")                       # no reaction: only the EMCY
    hb = HeartbeatSource(c, 0x7C, 0.05).start()
    time.sleep(0.4)
    mark = c.sniff.mark()
    hb.stop()
    assert c.wait_emcy(mark, 1, 0x8130) is not None
    mark = c.sniff.mark()
    c.send(0x77C, b"\x05")
    e = c.wait_emcy(mark, 1, 0x0000)
    assert e is not None and e[1] == 0 and c.read(1, 0x1001, 0, "<B") == 0 and c.read(1, 0x603F, 0, "<H") == 0


def test_nmt_heartbeat_consumer_time_zero_disabled(rig, c):
    need(rig.p.consumer, "no heartbeat consumer in this profile")
    c.write(1, 0x1016, 1, 0x7E << 16 | 0)
    hb = HeartbeatSource(c, 0x7E, 0.05).start()
    time.sleep(0.2)
    mark = c.sniff.mark()
    hb.stop()
    time.sleep(0.6)
    assert not c.emcys(mark, 1)


# ================================================================================================================
# SYNC window, EMCY and the error register
# ================================================================================================================
def _enable_cyclic(c, rig, nid: int = 1) -> None:
    target = cyclic_target(rig.p)
    configure_pdo(c, nid, True, 0, [target, (0x6040, 0, 16)], 1)
    c.write(nid, target[0], target[1], c.read(nid, 0x6064, 0, "<i"), "<i")
    assert c.enable(nid, rig.p.cyclic) == OE


def test_emcy_sync_window_zero_disables_the_watchdog(rig, c):
    c.write(1, 0x1006, 0, 0)
    _enable_cyclic(c, rig)
    c.nmt(0x01, 1)
    with SyncSource(c, 0.01):
        time.sleep(0.2)
    mark = c.sniff.mark()
    time.sleep(0.8)
    assert not c.emcys(mark, 1) and c.state(1) == OE


def _sync_loss(c, rig) -> tuple[int, int, bytes]:
    c.write(1, 0x1006, 0, 20000)                          # 20 ms
    _enable_cyclic(c, rig)
    c.nmt(0x01, 1)
    with SyncSource(c, 0.01):
        time.sleep(0.3)
        mark = c.sniff.mark()
    e = c.wait_emcy(mark, 1, 0x8700)
    assert e is not None, "no EMCY 0x8700 after the SYNC stopped"
    return e


def test_emcy_sync_window_lost_emcy(rig, c):
    e = _sync_loss(c, rig)
    assert e[1] & 0x11 == 0x11 and len(e[2]) == 8


def test_emcy_sync_loss_error_register_matches(rig, c):
    e = _sync_loss(c, rig)
    assert c.read(1, 0x1001, 0, "<B") == e[1]


def test_emcy_sync_loss_error_code(rig, c):
    _sync_loss(c, rig)
    assert c.read(1, 0x603F, 0, "<H") == 0x8700


def test_emcy_sync_loss_reaction_quick_stop(rig, c):
    _sync_loss(c, rig)                                    # 0x6007 default 3: quick stop with 0x605A
    want = QSA if c.read(1, 0x605A, 0, "<h") >= 5 else SOD
    assert c.wait_state(1, want, 3) == want


def test_emcy_sync_loss_cleared_with_error_reset(rig, c):
    _sync_loss(c, rig)
    mark = c.sniff.mark()
    c.sync()
    e = c.wait_emcy(mark, 1, 0x0000)
    assert e is not None and e[1] == 0
    assert c.read(1, 0x1001, 0, "<B") == 0 and c.read(1, 0x603F, 0, "<H") == 0


@pytest.mark.parametrize("code, register", [(0x2310, 0x03), (0x3210, 0x05), (0x4210, 0x09), (0x8611, 0x21),
                                            (0xFF01, 0x81)])
def test_emcy_error_register_bits(rig, c, code, register):
    mark = c.sniff.mark()
    rig.inject(f"emcy 1 {code:#06x}")
    e = c.wait_emcy(mark, 1, code, timeout=15)
    assert e is not None and e[1] == register, e
    assert c.read(1, 0x1001, 0, "<B") == register and c.read(1, 0x603F, 0, "<H") == code


def test_emcy_fault_reset_sends_error_reset(rig, c):
    mark = c.sniff.mark()
    rig.inject("overcurrent 1")
    assert c.wait_emcy(mark, 1, 0x2310, timeout=15) is not None
    assert c.wait_state(1, FAULT) == FAULT
    mark = c.sniff.mark()
    c.controlword(1, 0x80)
    e = c.wait_emcy(mark, 1, 0x0000)
    assert e is not None and e[1] == 0
    assert c.state(1) == SOD and c.read(1, 0x1001, 0, "<B") == 0 and c.read(1, 0x603F, 0, "<H") == 0


def test_emcy_cob_id_from_0x1014(c):
    assert c.read(1, 0x1014) & 0x7FF == 0x81


# ================================================================================================================
# CiA 402 device state machine
# ================================================================================================================
def test_ds402_boot_state_switch_on_disabled(c):
    sw = c.statusword(1)
    assert state_of(sw) == SOD and sw & 0x0200                 # remote


def test_ds402_transition_2_shutdown(c):
    c.controlword(1, 0x06)
    sw = c.statusword(1)
    assert state_of(sw) == READY and sw & 0x10                 # voltage enabled


def test_ds402_transitions_3_and_4(rig, c):
    assert c.enable(1, rig.p.cyclic) == OE


def test_ds402_transition_3_4_in_one_command(rig, c):
    c.write(1, 0x6060, 0, rig.p.cyclic, "<b")
    c.controlword(1, 0x06)
    c.controlword(1, 0x0F)
    assert c.state(1) == OE


@pytest.mark.parametrize("cw, want", [(0x07, SWITCHED_ON), (0x06, READY), (0x00, SOD)])
def test_ds402_transitions_5_8_9_from_operation_enabled(rig, c, cw, want):
    c.enable(1, rig.p.cyclic)
    c.controlword(1, cw)
    assert c.wait_state(1, want) == want


@pytest.mark.parametrize("cw", [0x00, 0x02])
def test_ds402_transitions_7_10_disable_voltage_and_quick_stop(c, cw):
    c.controlword(1, 0x06)
    c.controlword(1, cw)
    assert c.state(1) == SOD
    c.controlword(1, 0x06)
    c.controlword(1, 0x07)
    c.controlword(1, cw)
    assert c.state(1) == SOD


def test_ds402_enable_from_switch_on_disabled_ignored(c):
    c.controlword(1, 0x0F)
    assert c.state(1) == SOD


@pytest.mark.parametrize("option", range(9))
def test_ds402_quick_stop_option(rig, c, option):
    if option not in rig.p.qso:
        assert c.write_abort(1, 0x605A, 0, option, "<h") in ABORT_VALUE_RANGE
        return
    c.write(1, 0x605A, 0, option, "<h")
    c.enable(1, rig.p.cyclic)
    c.controlword(1, 0x02)
    final = QSA if option >= 5 else SOD
    assert c.wait_state(1, final) == final
    time.sleep(0.2)
    assert c.state(1) == final


@pytest.mark.parametrize("option", [5, 6, 7, 8])
def test_ds402_transition_16_back_to_operation_enabled(rig, c, option):
    need(option in rig.p.qso, f"quick stop option {option} not offered")
    c.write(1, 0x605A, 0, option, "<h")
    c.enable(1, rig.p.cyclic)
    c.controlword(1, 0x02)
    assert c.wait_state(1, QSA) == QSA
    c.controlword(1, 0x0F)
    assert c.wait_state(1, OE) == OE


def test_ds402_transition_12_disable_voltage_from_quick_stop(rig, c):
    need(6 in rig.p.qso, "no quick stop option 6")
    c.write(1, 0x605A, 0, 6, "<h")
    c.enable(1, rig.p.cyclic)
    c.controlword(1, 0x02)
    assert c.wait_state(1, QSA) == QSA
    c.controlword(1, 0x00)
    assert c.wait_state(1, SOD) == SOD


def test_ds402_quick_stop_options_2_without_enable_return(rig, c):
    c.write(1, 0x605A, 0, 2, "<h")
    c.enable(1, rig.p.cyclic)
    c.controlword(1, 0x02)
    assert c.wait_state(1, SOD) == SOD
    c.controlword(1, 0x0F)                                # transition 16 does not exist for option 2
    time.sleep(0.1)
    assert c.state(1) == SOD


@pytest.mark.parametrize("option", range(5))
def test_ds402_fault_reaction_option(rig, c, option):
    if option not in rig.p.fault_reactions:
        assert c.write_abort(1, 0x605E, 0, option, "<h") in ABORT_VALUE_RANGE
        return
    c.write(1, 0x605E, 0, option, "<h")
    configure_pdo(c, 1, False, 0, [(0x6041, 0, 16)], 1)
    _enable_cyclic(c, rig)
    c.nmt(0x01, 1)
    mark = c.sniff.mark()
    with SyncSource(c, 0.02):
        time.sleep(0.1)
        rig.inject("overcurrent 1")
        assert c.wait_emcy(mark, 1, 0x2310, timeout=15) is not None
        assert c.wait_state(1, FAULT) == FAULT
        time.sleep(0.1)
    seen = [state_of(struct.unpack("<H", f.data[:2])[0]) for f in tpdos(c, mark, 1)]
    assert FRA in seen, seen                              # the reaction was reported before FAULT
    assert seen.index(FRA) < len(seen) - 1 and seen[-1] == FAULT


@pytest.mark.parametrize("option, want", [(0, OE), (1, FAULT), (2, SOD), (3, "stop")])
def test_ds402_abort_connection_option(rig, c, option, want):
    c.write(1, 0x6007, 0, option, "<h")
    if rig.p.heartbeat:
        c.write(1, 0x1017, 0, 0, "<H")
    c.enable(1, rig.p.cyclic)
    mark = _guard_then_stop(c)                            # life guarding: the master went silent
    assert c.wait_emcy(mark, 1, 0x8130) is not None
    if want == "stop":
        qso = c.read(1, 0x605A, 0, "<h")
        want = QSA if qso >= 5 else SOD
    assert c.wait_state(1, want) == want
    time.sleep(0.2)
    assert c.state(1) == want


def test_ds402_fault_reset_on_rising_edge_only(rig, c):
    mark = c.sniff.mark()
    rig.inject("emcy 1 0x5000")
    assert c.wait_emcy(mark, 1, 0x5000, timeout=15) is not None and c.wait_state(1, FAULT) == FAULT
    c.controlword(1, 0x80)
    assert c.state(1) == SOD
    c.controlword(1, 0x86)                                # bit 7 held: shutdown acts, no second reset
    assert c.state(1) == READY


def test_ds402_fault_reset_outside_fault_has_no_effect(c):
    c.controlword(1, 0x06)
    c.controlword(1, 0x80)
    assert c.state(1) == SOD                              # 0x80 carries disable voltage (transition 7)


def test_ds402_cyclic_mode_statusword_bit_12(rig, c):
    c.enable(1, rig.p.cyclic)
    if rig.p.cyclic == 7:
        c.controlword(1, 0x1F)                            # IP: enable ip mode (bit 4)
    assert c.statusword(1) & 0x1000


def test_ds402_homing_on_current_position(rig, c):
    c.write(1, 0x6098, 0, 37, "<b")
    c.write(1, 0x607C, 0, 12345, "<i")
    c.enable(1, 6)
    c.controlword(1, 0x1F)
    t_end = time.monotonic() + 5
    while not c.statusword(1) & 0x1400 == 0x1400 and time.monotonic() < t_end:
        time.sleep(0.02)
    assert c.statusword(1) & 0x3400 == 0x1400                 # attained + target reached, no error
    assert abs(c.read(1, 0x6064, 0, "<i") - 12345) <= 2


# ================================================================================================================
# canopen's BaseNode402 against the mock
# ================================================================================================================
def test_basenode402_walks_to_operation_enabled_and_back_through_quick_stop(rig):
    from canopen import BaseNode402
    c = rig.c
    assert c.reset_node(5)
    eds = rosproc.REPO / ("config/drive_profiles/ip_user_units.eds" if rig.p.name == "ip_user_units"
                          else "src/hexaglide_drivers/hexaglide_drivers/data/hexaglide_drive.eds")
    # statusword + mode display in an event-driven TPDO (on change, and every 50 ms: canopen treats a TPDO it has
    # received twice as periodic and waits for the next one), controlword in an asynchronous RPDO
    disable_pdo(c, 5, False, 0)
    c.write(5, 0x1800, 5, 50, "<H")
    configure_pdo(c, 5, False, 0, [(0x6041, 0, 16), (0x6061, 0, 8)], 255)
    configure_pdo(c, 5, True, 0, [(0x6040, 0, 16)], 255)
    del c.net[5]                                          # the client's plain SDO node 5 makes room
    node = BaseNode402(5, str(eds))
    node.TIMEOUT_SWITCH_STATE_FINAL = node.TIMEOUT_SWITCH_OP_MODE = 5.0
    node.TIMEOUT_SWITCH_STATE_SINGLE = 2.0
    node.sdo.RESPONSE_TIMEOUT = 1.5
    node.sdo.MAX_RETRIES = 1
    c.net.add_node(node)
    try:
        node.nmt.state = "PRE-OPERATIONAL"
        node.setup_402_state_machine(read_pdos=True)
        for m in node.rpdo.map.values():    # udp_multicast echoes our own RPDOs; canopen would then call them
            if m.enabled:                   # periodic and stop sending the controlword
                c.net.unsubscribe(m.cob_id, m.on_message)
        node.nmt.state = "OPERATIONAL"
        mode = "CYCLIC SYNCHRONOUS POSITION" if rig.p.cyclic == 8 else "INTERPOLATED POSITION"
        node.op_mode = mode
        assert node.op_mode == mode
        node.state = "SWITCH ON DISABLED"
        node.state = "OPERATION ENABLED"
        assert node.state == "OPERATION ENABLED"
        if 6 in rig.p.qso:                                 # quick stop, stay (0x605A = 6), transition 16 back
            node.sdo[0x605A].raw = 6
            node.state = "QUICK STOP ACTIVE"
            assert node.state == "QUICK STOP ACTIVE"
            node.state = "OPERATION ENABLED"
            assert node.state == "OPERATION ENABLED"
        node.sdo[0x605A].raw = 2                           # quick stop -> SWITCH ON DISABLED by itself (12)
        node.controlword = 0x02
        t_end = time.monotonic() + 5
        while node.state != "SWITCH ON DISABLED" and time.monotonic() < t_end:
            time.sleep(0.02)
        assert node.state == "SWITCH ON DISABLED"
        node.state = "OPERATION ENABLED"
        assert node.state == "OPERATION ENABLED"
        node.state = "SWITCH ON DISABLED"
    finally:
        del c.net[5]
        c.net.add_node(c.nodes[5])
        c.reset_node(5)
