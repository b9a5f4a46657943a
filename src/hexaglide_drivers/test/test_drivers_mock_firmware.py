"""The mock drives' firmware in-process, frame by frame (python-can ``virtual`` bus, no master): what the outside
conformance matrix (tests/test_drives_conformance.py) cannot reach from the bus - a PDO configuration from a DCF
that cannot be served, a firmware exception in one drive - and the error bookkeeping across a re-enable."""
import itertools
import struct
import time

import can
import pytest

from hexaglide_drivers.config import eds_path, load_drive_config
from hexaglide_drivers.mock_drives import MockDriveSet

_chan = itertools.count()
EDS = str(eds_path())


def _rig(**drives):
    channel = f"hexaglide_fw_{next(_chan)}"
    cfg = load_drive_config(overrides={"bus": {"interface": "virtual", "channel": channel},
                                       "drives": drives, "mock": {"mechanism": "rigid", "sync_timeout": 0.001}})
    mock = MockDriveSet(cfg)
    client = can.Bus(interface="virtual", channel=channel)
    mock.start()
    return mock, client


def _frames(bus, seconds):
    out, t_end = [], time.monotonic() + seconds
    while time.monotonic() < t_end:
        m = bus.recv(0.01)
        if m is not None:
            out.append(m)
    return out


def _sdo_write(bus, nid, index, sub, value, size):
    cmd = 0x23 | ((4 - size) << 2)
    bus.send(can.Message(arbitration_id=0x600 + nid, is_extended_id=False,
                         data=struct.pack("<BHBI", cmd, index, sub, value)))
    for m in _frames(bus, 1.0):
        if m.arbitration_id == 0x580 + nid:
            return m.data[0]
    return None


@pytest.fixture
def closer():
    items = []
    yield items.append
    for mock, bus in items:
        mock.stop()
        bus.shutdown()


def test_dcf_mapping_that_cannot_be_served_is_an_emcy_and_the_others_go_on(tmp_path, closer):
    # node 2's DCF maps 8 bits of the 16-bit statusword in TPDO1 (valid): refused at NMT start with EMCY 0x8200
    text = open(EDS).read()
    text = text.replace("[1A00sub0]\nParameterName=Number of mapped objects\nObjectType=0x7\nDataType=0x0005\n"
                        "AccessType=rw\nDefaultValue=0",
                        "[1A00sub0]\nParameterName=Number of mapped objects\nObjectType=0x7\nDataType=0x0005\n"
                        "AccessType=rw\nDefaultValue=0\nParameterValue=1")
    text = text.replace("[1A00sub1]\nParameterName=Mapped object 1\nObjectType=0x7\nDataType=0x0007\n"
                        "AccessType=rw\nDefaultValue=0",
                        "[1A00sub1]\nParameterName=Mapped object 1\nObjectType=0x7\nDataType=0x0007\n"
                        "AccessType=rw\nDefaultValue=0\nParameterValue=0x60410008")
    bad = tmp_path / "node2.dcf"
    bad.write_text(text)
    good = []
    text_good = open(EDS).read().replace(
        "[1A00sub0]\nParameterName=Number of mapped objects\nObjectType=0x7\nDataType=0x0005\nAccessType=rw\n"
        "DefaultValue=0", "[1A00sub0]\nParameterName=Number of mapped objects\nObjectType=0x7\nDataType=0x0005\n"
        "AccessType=rw\nDefaultValue=0\nParameterValue=1").replace(
        "[1A00sub1]\nParameterName=Mapped object 1\nObjectType=0x7\nDataType=0x0007\nAccessType=rw\nDefaultValue=0",
        "[1A00sub1]\nParameterName=Mapped object 1\nObjectType=0x7\nDataType=0x0007\nAccessType=rw\nDefaultValue=0"
        "\nParameterValue=0x60410010")
    for n in (1, 3, 4, 5, 6):
        p = tmp_path / f"node{n}.dcf"
        p.write_text(text_good)
        good.append(str(p))
    eds = [good[0], str(bad)] + good[1:]
    mock, bus = _rig(eds=eds)
    closer((mock, bus))
    _frames(bus, 0.1)
    bus.send(can.Message(arbitration_id=0x000, is_extended_id=False, data=[0x01, 0]))   # NMT start all
    time.sleep(0.1)
    bus.send(can.Message(arbitration_id=0x080, is_extended_id=False, data=[]))
    frames = _frames(bus, 0.5)
    emcy = [m for m in frames if m.arbitration_id == 0x82]
    assert emcy and int.from_bytes(emcy[0].data[:2], "little") == 0x8200 and emcy[0].data[2] == 0x11
    tpdo = {m.arbitration_id for m in frames if 0x181 <= m.arbitration_id <= 0x186}
    assert tpdo == {0x181, 0x183, 0x184, 0x185, 0x186}                      # node 2's TPDO1 disabled, not silent PRE-OP
    assert [d.nmt for d in mock.drives] == [0x05] * 6
    assert [c.number for c in mock.drives[1].tpdo] == [2, 3, 4]              # TPDO1 left out, the rest built


def test_firmware_exception_in_one_drive_never_stops_the_others(closer):
    mock, bus = _rig()
    closer((mock, bus))

    def broken(command):
        raise RuntimeError("firmware bug")
    mock.drives[3].on_nmt = broken                                           # node 4
    _frames(bus, 0.1)
    bus.send(can.Message(arbitration_id=0x000, is_extended_id=False, data=[0x01, 0]))
    frames = _frames(bus, 0.3)
    assert [d.nmt for i, d in enumerate(mock.drives) if i != 3] == [0x05] * 5
    emcy = [m for m in frames if m.arbitration_id == 0x84]
    assert emcy and int.from_bytes(emcy[0].data[:2], "little") == 0x6100


def test_reenable_after_a_sync_loss_clears_0x603f_with_an_error_reset(closer):
    mock, bus = _rig(quick_stop_option=6)
    closer((mock, bus))
    d = mock.drives[0]
    for index, sub, value, size in ((0x1006, 0, 20000, 4), (0x605A, 0, 6, 2), (0x6060, 0, 8, 1)):
        assert _sdo_write(bus, 1, index, sub, value, size) == 0x60
    for cw in (0x06, 0x07, 0x0F):
        assert _sdo_write(bus, 1, 0x6040, 0, cw, 2) == 0x60
    bus.send(can.Message(arbitration_id=0x000, is_extended_id=False, data=[0x01, 1]))
    for _ in range(5):
        bus.send(can.Message(arbitration_id=0x080, is_extended_id=False, data=[]))
        time.sleep(0.01)
    frames = _frames(bus, 0.5)                                               # the SYNC stops
    assert any(m.arbitration_id == 0x81 and m.data[:2] == b"\x00\x87" for m in frames)
    assert d.state == "QUICK STOP ACTIVE" and d.error_code == 0x8700 and d.emcy.register == 0x11
    assert _sdo_write(bus, 1, 0x6040, 0, 0x0F, 2) == 0x60                    # transition 16: enable again
    assert d.state == "OPERATION ENABLED" and d.error_code == 0 and d.emcy.register == 0
    assert (0x0000, 0) in d.emcy.sent
