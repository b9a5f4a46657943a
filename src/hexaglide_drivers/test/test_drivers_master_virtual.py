"""DriveMaster against the mock drives on an in-process python-can `virtual` bus (no processes, no ROS).

Generous timeouts (in-process the mock's plant competes with the master for the GIL on a loaded machine); the
assertions are on behaviour (states, same-cycle halts, bounded errors), never on wall-clock timing.
"""
import itertools
import logging
import threading

import numpy as np
import pytest

from hexaglide_drivers import cia402 as ds
from hexaglide_drivers.budget import BusBudgetError
from hexaglide_drivers.config import load_drive_config
from hexaglide_drivers.master import CycleCommand, DriveError, DriveMaster
from hexaglide_drivers.mock_drives import MockDriveSet
from master_cycles import run_cycles

logging.getLogger("canopen").setLevel(logging.WARNING)
_chan = itertools.count()


def _cfg(mech="rigid", **extra):
    over = {"bus": {"interface": "virtual", "channel": f"hexaglide_unit_{next(_chan)}"},
            "cycle": {"period": 0.01, "max_missed_tpdo": 25, "realtime_priority": 0},
            "drives": {"heartbeat_period": 0.8, "master_heartbeat_timeout": 5.0},
            "master": {"sdo_timeout": 2.0, "state_timeout": 20.0},
            "mock": {"mechanism": mech, "sync_timeout": 1.0}}
    for k, v in extra.items():
        over.setdefault(k, {}).update(v)
    return load_drive_config(overrides=over)


@pytest.fixture
def rig(request):
    mech = getattr(request, "param", "rigid")
    cfg = _cfg(mech)
    mock = MockDriveSet(cfg)
    mock.start()
    master = DriveMaster(cfg)
    yield cfg, mock, master
    master.shutdown()
    mock.stop()


def _run(master, fn, seconds_of_cycles):
    """Run the master cycle for a number of cycles (counted in cycles, not wall time)."""
    return run_cycles(master, fn, int(round(seconds_of_cycles / master.cfg.cycle_period)))


def _enable_and_hold(master):
    """Configure, home and enable, then a cycle that holds for up to 60 s (the test sets ``stop``)."""
    master.configure()
    master.home()
    master.enable()
    return _run(master, lambda fb, i: None, 60.0)


def _ramp(master, distance, seconds=1.5):
    """Ramp every slider by ``distance`` [m] over 50 cycles from where it stands, hold; no fault on the way.
    Returns (start position, feedback log)."""
    start = {}

    def fn(fb, i):
        start.setdefault("p0", fb.position.copy())
        return CycleCommand(position=start["p0"] + distance * min(1.0, i / 50))

    th, stop, log = _run(master, fn, seconds)
    th.join(60)
    assert not master.faults(), master.faults()
    return start["p0"], log


def test_boot_configure_home_enable(rig):
    cfg, mock, master = rig
    budget = master.configure()
    assert budget.ok
    # the mapping was written by the master and read back by the slaves at NMT start
    assert all(sum(c.valid for c in d.rpdo) == len(cfg.rpdo) and sum(c.valid for c in d.tpdo) == len(cfg.tpdo)
               for d in mock.drives)
    ch = mock.drives[0].rpdo[0]
    assert ch.cob_id == 0x201 and ch.keys == [(0x607A, 0), (0x60B2, 0), (0x6040, 0)]
    assert mock.drives[2].store.get(0x1017) == 800 and mock.drives[2].store.get(0x6060) == 8
    assert mock.drives[0].store.get(0x60C2, 1) == 10 and mock.drives[0].store.get(0x60C2, 2) == -3
    with pytest.raises(RuntimeError, match="home"):
        master.enable()                      # no motion before homing
    master.home()
    master.enable()
    assert all(d.state == ds.OPERATION_ENABLED for d in mock.drives)
    diag = master.diagnostics()
    assert len(diag) == 7 and diag[-1]["values"]["bus_load_percent"]


def test_csp_sinusoid_bounded_error_and_same_cycle_halt_on_emcy(rig):
    cfg, mock, master = rig
    master.configure()
    master.home()
    master.enable()
    p0 = master.last_feedback.position if master.last_feedback else None
    start = {}
    injected = {}

    def fn(fb, i):
        if i == 0:
            start["p0"] = fb.position.copy()
        t = i * cfg.cycle_period
        a = 0.01 * min(1.0, t)
        w = 2 * np.pi * 0.5
        if i == 150 and fb.all_enabled:
            injected["cycle"] = fb.cycle
            mock.inject("emcy", 3, 0x2310)
        return CycleCommand(position=start["p0"] + a * np.sin(w * t), velocity=np.full(6, a * w * np.cos(w * t)))

    th, stop, log = _run(master, fn, 2.2)
    th.join(120)
    assert not th.is_alive()
    assert p0 is None or p0.shape == (6,)
    # tracking before the fault: the feedback of cycle k answers the command of cycle k-2 (k-3, k-4 when this loaded
    # machine delayed a reply past a cycle)
    def cmd(i):
        t = i * cfg.cycle_period
        return start["p0"] + 0.01 * min(1.0, t) * np.sin(2 * np.pi * 0.5 * t)
    err = [min(np.max(np.abs(log[i].position - cmd(i - lag))) for lag in (2, 3, 4))
           for i in range(50, 149) if log[i].all_enabled and log[i].fresh.all()]
    assert len(err) > 50
    assert np.percentile(err, 90) < 1e-3 and max(err) < 4e-3, (np.percentile(err, 90), max(err))
    # EMCY on slider_4 -> one synchronized halt, and the mock saw the quick stop of the other five at one SYNC
    assert master.halt_log, "no synchronized halt"
    h = master.halt_log[0]
    assert "slider_4" in h["reason"] and ("EMCY 0x2310" in h["reason"] or "FAULT" in h["reason"])
    others = [k for k in range(6) if k != 3]
    assert all(h["controlwords"][k] == ds.CW_QUICK_STOP for k in others)
    qs = {mock.quick_stop_sync[k] for k in others}
    assert len(qs) == 1, f"quick stop at different SYNCs: {mock.quick_stop_sync}"
    assert mock.drives[3].state == ds.FAULT
    assert all(mock.drives[k].state == ds.QUICK_STOP_ACTIVE for k in others)
    # recover: fault reset (bit-7 edge) + re-enable, all six back in OPERATION ENABLED
    master.recover()
    assert all(d.state == ds.OPERATION_ENABLED for d in mock.drives)
    assert ds.CW_FAULT_RESET in mock.drives[3].cw_log
    assert not master.faults()


def test_recover_while_running_and_halt_request(rig):
    cfg, mock, master = rig
    th, stop, log = _enable_and_hold(master)
    try:
        master.halt("operator halt")
        assert master.halt_log[-1]["reason"] == "operator halt"
        master.recover(timeout=20.0)
        assert all(s == ds.OPERATION_ENABLED for s in master.last_feedback.state) or \
            all(d.state == ds.OPERATION_ENABLED for d in mock.drives)
        mock.inject("overcurrent", 0)
        for _ in range(2000):
            if master.last_feedback is not None and master.last_feedback.halted:
                break
            threading.Event().wait(0.01)
        assert master.last_feedback.halted
        assert any("0x2310" in f or "FAULT" in f for f in master.faults())
        master.recover(timeout=20.0)
        assert all(d.state == ds.OPERATION_ENABLED for d in mock.drives)
    finally:
        stop.set()
        th.join(30)


def test_command_step_and_nonfinite_command_halt(rig):
    cfg, mock, master = rig
    master.configure()
    master.home()
    master.enable()

    def fn(fb, i):
        if i < 20:
            return CycleCommand(position=fb.position)
        return CycleCommand(position=fb.position + 0.2)      # 0.2 m in one cycle: refused

    th, stop, log = _run(master, fn, 0.5)
    th.join(60)
    assert master.halt_log and "command step" in master.halt_log[0]["reason"]
    # the refused step never reached the drives: the targets stayed at the actual positions
    assert all(abs(d.units.metres(d.target) - mock.plant.xm[d.k]) < 0.01 for d in mock.drives)
    master.recover()
    th, stop, log = _run(master, lambda fb, i: CycleCommand(position=np.full(6, np.nan)), 0.2)
    th.join(60)
    assert any("invalid cycle command" in h["reason"] for h in master.halt_log)


def test_heartbeat_loss_detected_within_three_periods(rig):
    cfg, mock, master = rig
    th, stop, log = _enable_and_hold(master)
    try:
        mock.inject("stop_heartbeat", 4)
        for _ in range(3000):
            if master.lost_detected_at is not None and master.last_feedback.halted:
                break
            threading.Event().wait(0.01)
        assert master.lost_detected_at is not None
        gap = master.lost_detected_at - master.lost_last_heartbeat
        assert cfg.heartbeat_timeout <= gap <= 3 * cfg.heartbeat_period
        assert "slider_5" in master.halt_log[-1]["reason"] and "heartbeat lost" in master.halt_log[-1]["reason"]
    finally:
        stop.set()
        th.join(30)


def test_drive_homing_method(rig):
    cfg, mock, master = rig
    master.cfg.homing = type(cfg.homing)(method="drive", drive_method=37, search_speed=0.02, zero_speed=0.005,
                                          acceleration=0.5, max_abs_error=0.002)
    master.configure()
    master.home()
    assert master.homed
    assert np.allclose(master.scaling.inc_to_position(master.image.pos), 0.0, atol=1e-6)
    assert sum("homed (method 37)" in e for e in mock.events) == 6
    master.enable()
    assert all(d.state == ds.OPERATION_ENABLED and d.mode == ds.MODE_CSP for d in mock.drives)


def test_over_budget_config_refused_before_touching_the_bus():
    cfg = _cfg(cycle={"period": 0.002})
    master = DriveMaster(cfg)
    try:
        with pytest.raises(BusBudgetError, match="REFUSED"):
            master.configure()
        assert not master.configured
    finally:
        master.shutdown()


def test_missing_drives_reported_by_name():
    cfg = _cfg(master={"boot_timeout": 0.3})
    master = DriveMaster(cfg)
    try:
        with pytest.raises(DriveError, match="slider_1 .node 1.*slider_6"):
            master.configure()
    finally:
        master.shutdown()


def test_position_glitch_and_silent_drive_halt_all(rig):
    cfg, mock, master = rig
    th, stop, log = _enable_and_hold(master)
    try:
        for _ in range(3000):
            if len(log) > 20:
                break
            threading.Event().wait(0.01)
        # one TPDO reports +100 mm on slider_2 (> 1.5 vmax T + window); under load two TPDOs can land in one
        # cycle and the master only sees the newer one, so inject again until a glitch was seen
        for _ in range(50):
            mock.inject("glitch", 1, 0.1)
            for _ in range(100):
                if master.halt_log:
                    break
                threading.Event().wait(0.01)
            if master.halt_log:
                break
        assert "slider_2: implausible position step" in master.halt_log[0]["reason"]
        master.recover(timeout=20.0)
        mock.inject("silent", 5)                # slider_6 drops off the bus (no TPDO, no heartbeat, no SDO)
        for _ in range(3000):
            if len(master.halt_log) > 1:
                break
            threading.Event().wait(0.01)
        reason = master.halt_log[1]["reason"]
        assert "slider_6" in reason and ("no TPDO" in reason or "heartbeat lost" in reason)
        assert all(master.halt_log[1]["controlwords"][k] == ds.CW_QUICK_STOP for k in range(5))
    finally:
        mock.inject("clear")                    # back on the bus so the teardown's SDO writes are answered
        stop.set()
        th.join(30)


def test_interpolated_position_mode_fallback():
    cfg = _cfg(cycle={"mode": "ip"}, pdo={"rpdo": [["ip_data", "controlword"]]})
    mock = MockDriveSet(cfg)
    mock.start()
    master = DriveMaster(cfg)
    try:
        master.configure()
        assert all(d.mode == ds.MODE_IP for d in mock.drives)
        master.home()
        master.enable()
        p0, log = _ramp(master, 0.002)
        # bit 4 (enable ip mode) was sent and the drives followed the 0x60C1:01 set-points
        assert all(d.cw & ds.CW_BIT4 for d in mock.drives)
        np.testing.assert_allclose(log[-1].position - p0, 0.002, atol=3e-4)
    finally:
        master.shutdown()
        mock.stop()


def test_mixed_bus_second_drive_profile_ip_user_units_node_guarding():
    """Nodes 1-3 the project's drive, nodes 4-6 the second profile (config/drive_profiles/ip_user_units.eds: IP only,
    2+2 PDOs of 4 entries, micrometres through the factor group, node guarding only, quick stop options 0..2)."""
    eds = ["hexaglide_drive.eds"] * 3 + ["drive_profiles/ip_user_units.eds"] * 3
    cfg = _cfg(cycle={"mode": "ip"}, drives={"eds": eds},
               pdo={"rpdo": [["ip_data", "controlword"]], "tpdo": [["position_actual", "statusword", "torque_actual"]]})
    mock = MockDriveSet(cfg)
    mock.start()
    master = DriveMaster(cfg)
    try:
        master.configure()
        facts = [ax.facts for ax in master.axes]
        assert [f.error_control for f in facts] == ["heartbeat"] * 3 + ["guarding"] * 3
        assert "product 0x00004C07" in master.axes[4].identity and "product 0x00004C02" in master.axes[0].identity
        assert len({ax.identity for ax in master.axes}) == 6                      # a serial number of its own each
        np.testing.assert_allclose(master.scaling.inc_per_m[3:], 1e6)             # micrometres
        np.testing.assert_allclose(master.scaling.inc_per_m[:3], 131072 * 3 / 0.125)
        assert list(master.quick_stop_options) == [6, 6, 6, 2, 2, 2]                            # 6 refused by nodes 4-6
        assert any("0x1006" in n for n in facts[4].notes)                          # no 0x60C2 there
        d5 = mock.drives[4]
        assert d5.store.get(0x1006) == 10000 and d5.store.get(0x100C) == 800 and d5.guard.active
        assert not any(c.valid for c in d5.tpdo[1:]) and not any(c.valid for c in d5.rpdo[1:])
        master.home()
        np.testing.assert_allclose(master.scaling.inc_to_position(master.image.pos), 0.0, atol=2e-6)
        master.enable()
        p0, log = _ramp(master, 0.003)
        np.testing.assert_allclose(log[-1].position - p0, 0.003, atol=3e-4)
        np.testing.assert_allclose(mock.plant.xm - mock.plant.xm[0], 0.0, atol=3e-4)   # units agree on all six
        # synchronized halt: nodes 1-3 stay in QUICK STOP ACTIVE (6), nodes 4-6 end in SWITCH ON DISABLED (2)
        th, stop, log = _run(master, lambda fb, i: None, 60.0)
        try:
            master.halt("operator halt")
            for _ in range(2000):
                if [d.state for d in mock.drives] == [ds.QUICK_STOP_ACTIVE] * 3 + [ds.SWITCH_ON_DISABLED] * 3:
                    break
                threading.Event().wait(0.01)
            assert [d.state for d in mock.drives] == [ds.QUICK_STOP_ACTIVE] * 3 + [ds.SWITCH_ON_DISABLED] * 3
            master.recover(timeout=20.0)
            assert all(d.state == ds.OPERATION_ENABLED for d in mock.drives)
        finally:
            stop.set()
            th.join(30)
    finally:
        master.shutdown()
        mock.stop()


def test_mock_serial_numbers_checked_by_the_master():
    serials = [0x48470000 + n for n in range(1, 7)]
    serials[2] = 0x48479999
    cfg = _cfg(drives={"identity": {"serial": serials}})
    mock = MockDriveSet(cfg)
    mock.start()
    master = DriveMaster(cfg)
    try:
        with pytest.raises(DriveError, match=r"slider_3 \(node 3\).*serial 0x48470003 on the bus, 0x48479999 expected"):
            master.configure()
    finally:
        master.shutdown()
        mock.stop()


def test_csp_servo_lag_is_the_p_loop_lag_without_feedforward_and_vanishes_with_0x60b1():
    """The mock's CSP servo (position P, Kv = mock.servo.position_gain) lags v / Kv behind the interpolated target
    when the master sends no velocity offset 0x60B1, as any P position loop does (docs/drivers.md, "Servo lag");
    with 0x60B1 = the commanded velocity the lag is gone. Measured with the drive's own 0x60F4 at constant speed."""
    v = 0.05
    lags = {}
    for ff in (False, True):
        cfg = _cfg(bus={"max_load": 0.9}, cycle={"period": 0.004},
                   pdo={"tpdo": [["position_actual", "statusword", "torque_actual"], ["following_error_actual"]]})
        kv = float(cfg.mock["servo"]["position_gain"])
        mock = MockDriveSet(cfg)
        mock.start()
        master = DriveMaster(cfg)
        try:
            master.configure()
            master.home()
            master.enable()
            st = {"x": 0.0}

            def fn(fb, i):
                st.setdefault("p0", fb.position.copy())
                vel = v * min(1.0, i / 50.0)
                st["x"] += vel * cfg.cycle_period
                return CycleCommand(position=st["p0"] + st["x"], velocity=np.full(6, vel if ff else 0.0))

            th, stop, log = _run(master, fn, 1.6)
            th.join(60)
            assert not master.faults(), master.faults()
            fe = np.array([fb.following_error for fb in log[150:] if fb.fresh.all()])
            assert len(fe) > 50
            lags[ff] = float(np.median(fe)) / v
        finally:
            master.shutdown()
            mock.stop()
    assert 0.8 / kv < lags[False] < 1.2 / kv, lags
    assert abs(lags[True]) < 0.1 / kv, lags
