"""DriveMaster against slaves written independently of the mock drives (no import of the mock or its firmware).

Each slave is a canopen ``LocalNode`` (SDO server) over an object dictionary built here in code, with a plain
CiA 402 state machine and an ideal axis (the position follows the target at once), on an in-process python-can
``virtual`` bus. Its EDS (or DCF) is exported from that dictionary and given to the master per node in
``drives.eds``. Checked: boot, configure (identity, probing, units, only the PDOs used, unused ones disabled),
run, synchronized halt, recover, shutdown; node guarding where there is no heartbeat; a DCF's values; and the
refusals: missing drive, wrong identity, wrong serial, a missing optional object that cannot be worked around.
"""
import itertools
import struct
import threading
import time

import can
import canopen
import numpy as np
import pytest
from canopen import objectdictionary as odm

from hexaglide_drivers.config import load_drive_config
from hexaglide_drivers.master import CycleCommand, DriveError, DriveMaster
from master_cycles import run_cycles

_chan = itertools.count()
U8, U16, U32, I8, I16, I32 = odm.UNSIGNED8, odm.UNSIGNED16, odm.UNSIGNED32, odm.INTEGER8, odm.INTEGER16, odm.INTEGER32
SW = {"SOD": 0x0250, "READY": 0x0231, "SWITCHED_ON": 0x0233, "OE": 0x0237, "QSA": 0x0217, "FAULT": 0x0218}
UM_PER_M = 1e6                       # the slaves count positions in micrometres (feed constant 0x6092 in um)
OFFSET_UM = 500000                   # their reading at lambda = 0


def _var(od, index, sub, name, dt, access="rw", default=0, pdo=False, parent=None):
    v = odm.ODVariable(name, index, sub)
    v.data_type, v.access_type, v.default, v.pdo_mappable = dt, access, default, pdo
    (parent.add_member if parent is not None else od.add_object)(v)
    return v


def _record(od, index, name, subs):
    r = odm.ODRecord(name, index)
    _var(od, index, 0, "count", U8, "ro", max(s for s, *_ in subs), parent=r)
    for s, n, dt, access, default, *pdo in subs:
        _var(od, index, s, n, dt, access, default, bool(pdo and pdo[0]), parent=r)
    od.add_object(r)


def make_od(node_id, product=0x1234, revision=0x10001, serial=None, heartbeat=True, ip_period=True, comm_cycle=True,
            n_rpdo=3, n_tpdo=2, modes=0xE0):
    """Object dictionary of one slave: what a small CiA 402 drive with user units (um) would have."""
    od = odm.ObjectDictionary()
    od.node_id = node_id
    _var(od, 0x1000, 0, "device type", U32, "ro", 0x00020192)
    _var(od, 0x1001, 0, "error register", U8, "ro", 0, True)
    _var(od, 0x1005, 0, "sync cob", U32, "rw", 0x80)
    if comm_cycle:
        _var(od, 0x1006, 0, "cycle period", U32, "rw", 0)
    _var(od, 0x100C, 0, "guard time", U16, "rw", 0)
    _var(od, 0x100D, 0, "life time factor", U8, "rw", 0)
    if heartbeat:
        _var(od, 0x1017, 0, "producer heartbeat", U16, "rw", 0)
        _record(od, 0x1016, "consumer heartbeat", [(1, "c1", U32, "rw", 0)])
    _record(od, 0x1018, "identity", [(1, "vendor", U32, "ro", 0x99), (2, "product", U32, "ro", product),
                                     (3, "revision", U32, "ro", revision),
                                     (4, "serial", U32, "ro", serial if serial is not None else 0x5000 + node_id)])
    for i in range(n_rpdo):
        # RPDO3 is a fixed one: its COB-ID cannot be written (the master must cope)
        _record(od, 0x1400 + i, f"rpdo{i + 1} comm", [(1, "cob", U32, "ro" if i == 2 else "rw",
                                                       0x200 + 0x100 * i + node_id), (2, "type", U8, "rw", 255)])
        _record(od, 0x1600 + i, f"rpdo{i + 1} map", [(s, f"m{s}", U32, "rw", 0) for s in range(1, 5)]
                + [(0, "n", U8, "rw", 0)])
    for i in range(n_tpdo):
        # TPDO2 is enabled at boot: the master must disable what it does not use
        _record(od, 0x1800 + i, f"tpdo{i + 1} comm", [(1, "cob", U32, "rw", 0x180 + 0x100 * i + node_id),
                                                       (2, "type", U8, "rw", 255)])
        _record(od, 0x1A00 + i, f"tpdo{i + 1} map", [(s, f"m{s}", U32, "rw", 0) for s in range(1, 5)]
                + [(0, "n", U8, "rw", 0)])
    for index, name, dt, access, default, pdo in (
            (0x603F, "error code", U16, "ro", 0, True), (0x6040, "controlword", U16, "rw", 0, True),
            (0x6041, "statusword", U16, "ro", 0, True), (0x605A, "quick stop option", I16, "rw", 2, False),
            (0x6060, "mode", I8, "rw", 0, True), (0x6061, "mode display", I8, "ro", 0, True),
            (0x6064, "position actual", I32, "ro", 0, True), (0x6065, "fe window", U32, "rw", 0, False),
            (0x6076, "rated torque", U32, "ro", 4770, False), (0x6077, "torque actual", I16, "ro", 0, True),
            (0x607A, "target position", I32, "rw", 0, True), (0x607F, "max velocity", U32, "rw", 0, False),
            (0x6085, "quick stop decel", U32, "rw", 0, False), (0x60B1, "velocity offset", I32, "rw", 0, True),
            (0x60B2, "torque offset", I16, "rw", 0, True), (0x6502, "modes", U32, "ro", modes, False),
            (0x2000, "manufacturer parameter", U32, "rw", 0, False)):
        _var(od, index, 0, name, dt, access, default, pdo)
    _record(od, 0x607D, "limits", [(1, "min", I32, "rw", -(2 ** 31)), (2, "max", I32, "rw", 2 ** 31 - 1)])
    _record(od, 0x608F, "encoder", [(1, "inc", U32, "ro", 131072), (2, "revs", U32, "ro", 1)])
    _record(od, 0x6091, "gear", [(1, "motor", U32, "ro", 3), (2, "shaft", U32, "ro", 1)])
    _record(od, 0x6092, "feed", [(1, "feed", U32, "ro", 125000), (2, "revs", U32, "ro", 1)])   # 125 mm = 125000 um
    _record(od, 0x60C1, "ip data", [(1, "ip1", I32, "rw", 0, True)])
    if ip_period:
        _record(od, 0x60C2, "ip period", [(1, "value", U8, "rw", 1), (2, "index", I8, "rw", -3)])
    return od


class _Net:
    """The send side of a canopen network for a LocalNode; periodic tasks are not used (tick() beats)."""

    class _Task:
        def stop(self):
            pass

        def update(self, data):
            pass

    def __init__(self, send):
        self.send = send

    def send_message(self, cob, data, remote=False):
        self.send(cob, data)

    def send_periodic(self, cob, data, period, remote=False):
        return self._Task()


class Slave:
    """One plain CiA 402 drive: NMT, heartbeat or node guarding, SDO, SYNC-driven PDOs, an ideal axis."""

    TRANSITIONS = {("SOD", 0x06): "READY", ("READY", 0x07): "SWITCHED_ON", ("READY", 0x0F): "OE",
                   ("SWITCHED_ON", 0x0F): "OE", ("SWITCHED_ON", 0x06): "READY", ("OE", 0x07): "SWITCHED_ON",
                   ("OE", 0x06): "READY", ("OE", 0x02): "QSA", ("QSA", 0x0F): "OE"}

    def __init__(self, od, bus):
        self.node = canopen.LocalNode(od.node_id, od)
        self.id = od.node_id
        self.bus = bus
        self.node.network = _Net(self.send)          # canopen's NmtSlave.heartbeat is replaced by tick() below
        self.node.sdo.network = self.node.network
        self.node.nmt.network = self.node.network
        self.node.add_write_callback(self._on_write)
        self.node.add_read_callback(self._on_read)
        self.nmt = 0x7F
        self.state = "SOD"
        self.cw = 0
        self.lam = 0.0
        self.rpdo_log: list[tuple[int, bytes]] = []
        self.cw_log: list[int] = []
        self.guard_toggle = 0
        self.mute = False
        self.next_hb = 0.0

    def send(self, cob, data, rtr=False):
        if not self.mute:
            self.bus.send(can.Message(arbitration_id=cob, data=bytes(data), is_extended_id=False))

    def value(self, index, sub=0):
        return self.node.sdo.upload(index, sub)

    def u32(self, index, sub=0):
        return struct.unpack("<I", self.node.sdo.upload(index, sub)[:4].ljust(4, b"\0"))[0]

    def _on_read(self, index, subindex, od):
        if index == 0x6041:
            return SW[self.state]
        if index == 0x6064:
            return int(round(self.lam * UM_PER_M + OFFSET_UM))
        if index == 0x6061:
            return struct.unpack("<b", self.node.sdo.upload(0x6060, 0))[0]
        return None

    def _on_write(self, index, subindex, od, data):
        if index == 0x6040:
            self.controlword(struct.unpack("<H", data)[0])
        elif index in (0x607A, 0x60C1):
            self.target = struct.unpack("<i", data)[0]

    def controlword(self, cw):
        if cw != self.cw:
            self.cw_log.append(cw)
        prev, self.cw = self.cw, cw
        if self.state == "FAULT":
            if cw & 0x80 and not prev & 0x80:
                self.state = "SOD"
            return
        cmd = 0x00 if not cw & 0x02 else (0x02 if not cw & 0x04 else cw & 0x0F)
        if cmd in (0x00,) and self.state != "SOD" or cmd == 0x02 and self.state in ("READY", "SWITCHED_ON"):
            self.state = "SOD"
            return
        self.state = self.TRANSITIONS.get((self.state, cmd), self.state)

    def mapping(self, base):
        out = []
        for n in range(4):
            if base + n not in self.node.object_dictionary:
                break
            comm = base - 0x200 + n
            cob = self.u32(comm, 1)
            count = self.value(base + n, 0)[0]
            entries = [self.u32(base + n, s) for s in range(1, count + 1)]
            out.append((cob, entries))
        return out

    def on_sync(self):
        if self.nmt != 0x05 or self.mute:
            return
        for cob, entries in self.mapping(0x1A00):
            if cob & 0x80000000 or not entries:
                continue
            data = b""
            for e in entries:
                index, sub, bits = e >> 16, (e >> 8) & 0xFF, e & 0xFF
                raw = self.node.get_data(index, sub)
                data += raw[:bits // 8]
            self.send(cob & 0x7FF, data)
        for cob, data in self.rpdo_log:
            self.apply_rpdo(cob, data)
        self.rpdo_log.clear()

    def apply_rpdo(self, cob, data):
        for c, entries in self.mapping(0x1600):
            if c & 0x80000000 or c & 0x7FF != cob:
                continue
            off = 0
            for e in entries:
                index, bits = e >> 16, e & 0xFF
                chunk = data[off:off + bits // 8]
                off += bits // 8
                if index == 0x6040:
                    self.controlword(struct.unpack("<H", chunk)[0])
                elif index in (0x607A, 0x60C1) and self.state == "OE":
                    self.lam = (struct.unpack("<i", chunk)[0] - OFFSET_UM) / UM_PER_M     # an ideal axis

    def on_nmt(self, cmd):
        if cmd in (0x81, 0x82):
            if cmd == 0x81:
                self.node.data_store.clear()
                self.state = "SOD"
            else:
                for i in [i for i in self.node.data_store if 0x1000 <= i < 0x2000]:
                    del self.node.data_store[i]
            self.guard_toggle = 0
            self.send(0x700 + self.id, b"\0")
            self.nmt = 0x7F
        elif cmd == 0x01:
            self.nmt = 0x05
        elif cmd == 0x02:
            self.nmt = 0x04
        elif cmd == 0x80:
            self.nmt = 0x7F

    def tick(self, now):
        od = self.node.object_dictionary
        hb = struct.unpack("<H", self.value(0x1017))[0] if 0x1017 in od else 0
        if hb and now >= self.next_hb:
            self.send(0x700 + self.id, bytes([self.nmt]))
            self.next_hb = now + hb / 1000.0

    def on_guard(self):
        od = self.node.object_dictionary
        if 0x1017 in od and struct.unpack("<H", self.value(0x1017))[0]:
            return
        self.send(0x700 + self.id, bytes([self.guard_toggle | self.nmt]))
        self.guard_toggle ^= 0x80


class SlaveSet:
    """The slaves on one virtual bus, served by one thread."""

    def __init__(self, channel, ods):
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.slaves = {od.node_id: Slave(od, self.bus) for od in ods}
        self.sync_count = 0
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()
        for s in self.slaves.values():
            s.send(0x700 + s.id, b"\0")

    def _run(self):
        while not self._stop.is_set():
            msg = self.bus.recv(0.005)
            now = time.monotonic()
            if msg is not None:
                cid = msg.arbitration_id
                if msg.is_remote_frame and 0x700 < cid < 0x780 and cid - 0x700 in self.slaves:
                    self.slaves[cid - 0x700].on_guard()
                elif cid == 0 and len(msg.data) >= 2:
                    for s in self.slaves.values():
                        if msg.data[1] in (0, s.id):
                            s.on_nmt(msg.data[0])
                elif cid == 0x80:
                    self.sync_count += 1
                    for s in self.slaves.values():
                        s.on_sync()
                elif 0x600 < cid < 0x680 and cid - 0x600 in self.slaves:
                    s = self.slaves[cid - 0x600]
                    if not s.mute:
                        s.node.sdo.on_request(cid, msg.data, 0)
                elif 0x200 <= cid < 0x580:
                    for s in self.slaves.values():
                        if s.nmt == 0x05:
                            s.rpdo_log.append((cid, bytes(msg.data)))
            for s in self.slaves.values():
                s.tick(now)

    def close(self):
        self._stop.set()
        self._th.join(2)
        self.bus.shutdown()


# ------------------------------------------------------------------------------------------------------------------
def _rig(tmp_path, ods, identity=None, slave_ods=None, **extra):
    """Master config with the EDS/DCF of ``ods`` per node, and the slaves of ``slave_ods`` (default: ``ods``)."""
    channel = f"hexaglide_slaves_{next(_chan)}"
    paths = []
    for od in ods:
        p = tmp_path / f"slave_{od.node_id}.{'dcf' if getattr(od, 'dcf', False) else 'eds'}"
        odm.export_od(od, str(p), doc_type="dcf" if getattr(od, "dcf", False) else "eds")
        paths.append(str(p))
    while len(paths) < 6:
        paths.append(paths[-1])
    over = {"bus": {"interface": "virtual", "channel": channel},
            "cycle": {"period": 0.01, "max_missed_tpdo": 25, "realtime_priority": 0},
            "drives": {"heartbeat_period": 0.3, "master_heartbeat_timeout": 5.0, "eds": paths,
                       "identity": identity or {}},
            "master": {"sdo_timeout": 1.0, "state_timeout": 10.0, "boot_timeout": 1.0},
            "scaling": {"offset": int(OFFSET_UM * 131072 * 3 / 125000)},   # [increments] the slaves' lambda = 0
            "mock": {"mechanism": "rigid"}}
    for k, v in extra.items():
        over.setdefault(k, {}).update(v)
    cfg = load_drive_config(overrides=over)
    slaves = SlaveSet(channel, slave_ods if slave_ods is not None else ods)
    return cfg, slaves, DriveMaster(cfg)


@pytest.fixture
def closer():
    items = []
    yield items.append
    for x in reversed(items):
        try:
            (x.shutdown if isinstance(x, DriveMaster) else x.close)()
        except Exception:  # noqa: BLE001
            pass


def test_boot_configure_run_halt_recover_shutdown(tmp_path, closer):
    cfg, slaves, master = _rig(tmp_path, [make_od(n) for n in range(1, 7)])
    closer(slaves), closer(master)
    master.configure()
    s1 = slaves.slaves[1]
    # identity, units (0x608F x 0x6091 / 0x6092: um), error control and only the PDOs in drives.yaml
    assert "product 0x00001234" in master.axes[0].identity
    assert master.axes[0].facts.error_control == "heartbeat"
    np.testing.assert_allclose(master.scaling.inc_per_m, UM_PER_M)
    assert s1.u32(0x1017) == 300 and s1.u32(0x1016, 1) == (127 << 16 | 5000) and s1.u32(0x1006) == 10000
    rp, tp = s1.mapping(0x1600), s1.mapping(0x1A00)
    assert [hex(e >> 16) for e in rp[0][1]] == ["0x607a", "0x60b2", "0x6040"] and not rp[0][0] & 0x80000000
    assert [hex(e >> 16) for e in rp[1][1]] == ["0x60b1"] and not rp[1][0] & 0x80000000
    assert rp[2][0] == 0x401                                                   # fixed (read-only), left as is
    assert not tp[0][0] & 0x80000000 and tp[1][0] & 0x80000000                 # unused TPDO2 disabled
    assert any("RPDO3 cannot be disabled" in n for n in master.axes[0].facts.notes)
    master.home()
    np.testing.assert_allclose(master.last_feedback.position if master.last_feedback else
                               master.scaling.inc_to_position(master.image.pos), 0.0, atol=1e-6)
    master.enable()
    assert all(s.state == "OE" for s in slaves.slaves.values())
    start = {}

    def fn(fb, i):
        start.setdefault("p0", fb.position.copy())
        return CycleCommand(position=start["p0"] + 0.01 * np.sin(np.pi * i * cfg.cycle_period) * min(1, i / 20))

    th, stop, log = run_cycles(master, fn, 150)
    th.join(60)
    assert not master.faults(), master.faults()
    # the ideal slaves answer the command of two SYNCs before (k-2), scaled back from micrometres
    errs = [np.max(np.abs(log[i].position - (start["p0"] + 0.01 * np.sin(np.pi * (i - 2) * cfg.cycle_period)
                                             * min(1, (i - 2) / 20))))
            for i in range(30, 150) if log[i].fresh.all()]
    assert len(errs) > 50 and np.percentile(errs, 90) < 2e-6, np.percentile(errs, 90)
    # synchronized halt: the quick stop reaches all six with one SYNC, recover brings them back
    th, stop, log = run_cycles(master, lambda fb, i: None, 10_000)
    try:
        for _ in range(200):
            if len(log) > 10:
                break
            time.sleep(0.01)
        master.halt("test halt")
        assert master.halt_log[-1]["controlwords"] == [0x02] * 6
        for _ in range(500):
            if all(s.state == "QSA" for s in slaves.slaves.values()):
                break
            time.sleep(0.01)
        assert all(s.state == "QSA" for s in slaves.slaves.values())
        master.recover(timeout=10)
        assert all(s.state == "OE" for s in slaves.slaves.values())
    finally:
        stop.set()
        th.join(30)
    master.shutdown()
    assert all(s.cw_log[-1] == 0x06 and s.state == "READY" for s in slaves.slaves.values())


def test_node_guarding_where_there_is_no_heartbeat(tmp_path, closer):
    cfg, slaves, master = _rig(tmp_path, [make_od(n, heartbeat=False) for n in range(1, 7)],
                               cycle={"max_missed_tpdo": 1000})       # only the guarding may see it
    closer(slaves), closer(master)
    master.configure()
    assert all(ax.facts.error_control == "guarding" for ax in master.axes)
    s3 = slaves.slaves[3]
    assert s3.u32(0x100C) == 300 and s3.value(0x100D)[0] == 3
    assert "node guarding" in master.budget.table()
    master.home()
    master.enable()
    th, stop, log = run_cycles(master, lambda fb, i: None, 10_000)
    try:
        s3.mute = True                                  # slider_3 stops answering the guarding requests
        for _ in range(500):
            if master.halt_log:
                break
            time.sleep(0.01)
        assert "slider_3" in master.halt_log[0]["reason"] and "guarding" in master.halt_log[0]["reason"]
    finally:
        s3.mute = False
        stop.set()
        th.join(30)


def test_dcf_values_written_before_the_master_s_own(tmp_path, closer):
    ods = [make_od(n) for n in range(1, 7)]
    for od in ods:
        od[0x2000].value = 0xC0FFEE                     # a commissioned value in the DCF
        od[0x2000].value_raw = "0xC0FFEE"
        od.dcf = True
    cfg, slaves, master = _rig(tmp_path, ods)
    closer(slaves), closer(master)
    master.configure()
    assert all(s.u32(0x2000) == 0xC0FFEE for s in slaves.slaves.values())


def test_missing_drive_refused_by_name(tmp_path, closer):
    cfg, slaves, master = _rig(tmp_path, [make_od(n) for n in range(1, 6)] + [make_od(7)])
    closer(slaves), closer(master)
    with pytest.raises(DriveError, match=r"slider_6 \(node 6\)") as e:
        master.configure()
    assert "slider_1" not in str(e.value)


def test_wrong_identity_refused_with_both_values(tmp_path, closer):
    ods = [make_od(n) for n in range(1, 7)]
    on_bus = [make_od(n, product=0x4321 if n == 3 else 0x1234) for n in range(1, 7)]   # another drive on node 3
    cfg, slaves, master = _rig(tmp_path, ods, slave_ods=on_bus)
    closer(slaves), closer(master)
    with pytest.raises(DriveError) as e:
        master.configure()
    text = str(e.value)
    assert "slider_3 (node 3)" in text and "0x00004321" in text and "0x00001234" in text, text


def test_wrong_serial_refused_when_configured(tmp_path, closer):
    ods = [make_od(n) for n in range(1, 7)]
    serials = [0x5000 + n for n in range(1, 7)]
    serials[4] = 0x5999
    cfg, slaves, master = _rig(tmp_path, ods, identity={"serial": serials})
    closer(slaves), closer(master)
    with pytest.raises(DriveError, match=r"slider_5 \(node 5\).*serial 0x00005005 on the bus, 0x00005999 expected"):
        master.configure()


def test_missing_optional_object_worked_around_or_refused(tmp_path, closer):
    # IP mode without 0x60C2: the drive interpolates over 0x1006 (worked around)
    ods = [make_od(n, ip_period=False) for n in range(1, 7)]
    cfg, slaves, master = _rig(tmp_path, ods, cycle={"mode": "ip"}, pdo={"rpdo": [["ip_data", "controlword"]]})
    closer(slaves), closer(master)
    master.configure()
    assert any("0x1006" in n for n in master.axes[0].facts.notes)
    master.shutdown()
    slaves.close()
    # ... and without 0x1006 either: refused, naming the drive and the objects
    ods = [make_od(n, ip_period=False, comm_cycle=False) for n in range(1, 7)]
    cfg, slaves, master = _rig(tmp_path, ods, cycle={"mode": "ip"}, pdo={"rpdo": [["ip_data", "controlword"]]})
    closer(slaves), closer(master)
    with pytest.raises(DriveError, match=r"slider_1 \(node 1\).*neither 0x60C2 nor 0x1006"):
        master.configure()


def test_pdo_capacity_and_mode_refusals(tmp_path, closer):
    ods = [make_od(n, n_rpdo=1) for n in range(1, 7)]  # one RPDO, drives.yaml maps two
    cfg, slaves, master = _rig(tmp_path, ods)
    closer(slaves), closer(master)
    with pytest.raises(DriveError, match=r"slider_1 \(node 1\): pdo.rpdo needs 2 RPDOs, the drive has 1"):
        master.configure()
    master.shutdown()
    slaves.close()
    ods = [make_od(n, modes=0x60) for n in range(1, 7)]  # IP + homing only
    cfg, slaves, master = _rig(tmp_path, ods)
    closer(slaves), closer(master)
    with pytest.raises(DriveError, match=r"lack mode 8 \(CSP\); set cycle.mode"):
        master.configure()
