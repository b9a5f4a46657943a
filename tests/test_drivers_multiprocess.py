"""Drivers through the real interface: the mock_drives process and the master (in this test process, or the
canopen_driver process), all real, talking CANopen over the test's bus (``can_bus``: kernel-mediated udp_multicast in
the run's private network namespace, else the python-can-remote hub on 127.0.0.1).

The master runs in the test process beside an rclpy test node, so the tests run the cycle at 100 Hz with tolerant
TPDO/SYNC watchdogs and assert behaviour (states, same-SYNC halts, bounded errors, detection within the configured
number of heartbeat periods as measured by the master itself), never wall-clock performance.
bench/bench_can_cycle.py prints the timing figures.
"""
from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from master_cycles import run_cycles
from rosproc import RosTestNode, missing_entry_reason, params, wait_for

pytestmark = pytest.mark.ros

for _exe in ("mock_drives", "canopen_driver"):
    _why = missing_entry_reason("hexaglide_drivers", _exe)
    if _why:
        pytest.skip(_why, allow_module_level=True)

PERIOD = 0.01
HB = 0.4          # heartbeat gaps of ~0.5 s were measured on this loaded machine with a 0.2 s period
MOCK_OVERRIDES = '"{mock: {sync_timeout: 1.0}}"'


def _master_cfg(spec, **extra):
    from hexaglide_drivers.config import load_drive_config
    over = {**spec.drive_overrides(),
            "cycle": {"period": PERIOD, "max_missed_tpdo": 60},
            "drives": {"heartbeat_period": HB, "master_heartbeat_timeout": 1.5},
            "master": {"sdo_timeout": 2.0, "state_timeout": 20.0, "boot_timeout": 20.0}}
    for k, v in extra.items():
        over.setdefault(k, {}).update(v)
    return load_drive_config(overrides=over)


@pytest.fixture
def bus(proc_manager, can_bus):
    """The test's CAN bus + the mock_drives process; yields (bus spec, mock process)."""
    mock = proc_manager.start("hexaglide_drivers", "mock_drives",
                              ros_args=params(**can_bus.mock_params()) + ["-p", f"overrides:={MOCK_OVERRIDES}"])
    mock.wait_for_log(r"mock drives up", timeout=60)
    return can_bus, mock


def _sniffer(spec):
    """A passive python-can bus on the test's CAN bus."""
    import can
    if spec.interface == "udp_multicast":
        return can.Bus(interface="udp_multicast", channel=spec.channel, port=spec.port, fd=False)
    return can.Bus(interface="remote", channel=f"ws://127.0.0.1:{spec.port}/")


def _set_mock_param(rt: RosTestNode, name: str, value: str):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    req = SetParameters.Request()
    req.parameters = [Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                                  string_value=value))]
    resp = rt.call_service(SetParameters, "/hexaglide/mock_drives/set_parameters", req, timeout=30)
    assert resp.results[0].successful, resp.results[0].reason


def test_boot_enable_csp_sinusoid_and_balance_wrench(bus):
    from geometry_msgs.msg import WrenchStamped
    from hexaglide_drivers.master import CycleCommand, DriveMaster
    spec, mock = bus
    # a second TPDO carries the drive's own following error 0x60F4 (fits the budget at 100 Hz)
    cfg = _master_cfg(spec, pdo={"tpdo": [["position_actual", "statusword", "torque_actual"], ["following_error_actual"]]})
    master = DriveMaster(cfg)
    try:
        master.configure()
        master.home()
        master.enable()
        amp, f = 0.02, 0.5
        w = 2 * np.pi * f
        ref = {}

        def fn(fb, i):
            if i == 0:
                ref["p0"] = fb.position.copy()
            t = i * PERIOD
            a = amp * min(1.0, t / 1.0)
            ref.setdefault("cmd", []).append(ref["p0"] + a * np.sin(w * t))
            return CycleCommand(position=ref["cmd"][-1], velocity=np.full(6, a * w * np.cos(w * t)))

        with RosTestNode() as rt:
            wr = rt.subscribe_collect("/hexaglide/balance/wrench", WrenchStamped)
            th, stop, log = run_cycles(master, fn, int(4.0 / PERIOD), daemon=True)
            th.join(120)
            assert not th.is_alive()
            rt.wait_for_messages("/hexaglide/balance/wrench", 5, timeout=30)
        assert not master.faults(), master.faults()
        assert all(fb.all_enabled for fb in log[5:])
        # drive-side following error (0x60F4, position demand - actual at each SYNC), CSP with velocity offset
        fe = np.array([fb.following_error for fb in log[100:] if fb.fresh.all()])
        assert fe.shape[0] > 30 and fe.shape[1] == 6
        # (a late SYNC leaves the velocity offset acting on a finished segment, as on a real drive: the tail of the
        # distribution is the loaded machine's SYNC jitter, the median the servo lag)
        afe = np.abs(fe)
        assert np.median(afe) < 0.5e-3, f"median |following error| {np.median(afe) * 1e3:.2f} mm"
        assert np.percentile(afe, 95) < 1.5e-3, f"p95 |following error| {np.percentile(afe, 95) * 1e3:.2f} mm"
        assert np.max(afe) < 5.0e-3 < cfg.following_error_window[0], f"max {np.max(afe) * 1e3:.2f} mm"
        # master side: the feedback of SYNC k answers the command written before SYNC k-1 (two cycles); when the
        # loaded hub delays a reply past the next cycle the feedback is one cycle older - compare with lags 2..4
        cmds = np.array(ref["cmd"])
        pos = np.array([fb.position for fb in log])
        fresh = np.array([fb.fresh.all() for fb in log])
        errs = []
        for j in range(110, len(log)):
            if fresh[j]:
                errs.append(min(np.max(np.abs(pos[j] - cmds[j - lag])) for lag in (2, 3, 4)))
        assert len(errs) > 30
        assert np.percentile(errs, 90) < 1.5e-3 and max(errs) < 8e-3, (np.percentile(errs, 90), max(errs))
        moved = pos[:, 0].max() - pos[:, 0].min()
        assert moved > 1.5 * amp, f"slider_1 moved only {moved * 1e3:.1f} mm"
        # the balance carries the payload (tower + rotor 10 kg in hexaglide.yaml): about -98 N along z at rest
        fz = np.array([m.wrench.force.z for m in wr])
        assert all(m.header.frame_id == "hexaglide_platform" for m in wr)      # moment about the TCP, platform axes
        assert np.all(np.abs(fz + 98.1) < 30.0), fz
    finally:
        master.shutdown()


def test_emcy_halts_all_six_in_the_same_cycle_then_recover(bus):
    from hexaglide_drivers import cia402 as ds
    from hexaglide_drivers.master import DriveMaster
    spec, mock = bus
    master = DriveMaster(_master_cfg(spec))
    try:
        master.configure()
        master.home()
        master.enable()
        th, stop, log = run_cycles(master, lambda fb, i: None, None, daemon=True)
        try:
            wait_for(lambda: len(log) > 30 and log[-1].all_enabled, 60)
            with RosTestNode() as rt:
                _set_mock_param(rt, "inject_fault", "emcy 4 0x2310")
            wait_for(lambda: master.halt_log and len(log) > 0
                     and sum(s == ds.QUICK_STOP_ACTIVE for s in log[-1].state) == 5, 60)
            h = master.halt_log[0]
            assert "slider_4" in h["reason"]
            others = [k for k in range(6) if k != 3]
            assert [h["controlwords"][k] for k in others] == [ds.CW_QUICK_STOP] * 5
            # the quick stop reached the five others with the same SYNC: they report it first in the same cycle
            first = {}
            for fb in log:
                for k in others:
                    if k not in first and fb.state[k] == ds.QUICK_STOP_ACTIVE:
                        assert fb.fresh[k]
                        first[k] = fb.cycle
            assert len(set(first.values())) == 1, first
            assert log[-1].state[3] == ds.FAULT
            assert any("EMCY 0x2310" in f for f in master.faults())
            # recover: fault reset by a bit-7 edge, all six back in OPERATION ENABLED, faults cleared
            master.recover(timeout=30)
            wait_for(lambda: log[-1].all_enabled and not log[-1].halted, 30)
            assert not master.faults()
        finally:
            stop.set()
            th.join(30)
    finally:
        master.shutdown()


def test_mock_killed_loss_detected_within_three_heartbeat_periods(bus):
    from hexaglide_drivers.master import DriveMaster
    spec, mock = bus
    cfg = _master_cfg(spec, cycle={"max_missed_tpdo": 1000})   # only the heartbeat consumer may detect it here
    master = DriveMaster(cfg)
    try:
        master.configure()
        master.home()
        master.enable()
        th, stop, log = run_cycles(master, lambda fb, i: None, None, daemon=True)
        try:
            wait_for(lambda: len(log) > 30 and log[-1].all_enabled, 60)
            os.killpg(mock.pgid, signal.SIGKILL)           # the process this test started, by its pid
            mock.popen.wait(10)
            wait_for(lambda: master.lost_detected_at is not None and log[-1].halted, 30)
            gap = master.lost_detected_at - master.lost_last_heartbeat
            assert gap <= 3 * cfg.heartbeat_period, f"lost after {gap:.3f} s > 3 x {cfg.heartbeat_period} s"
            assert any("heartbeat lost" in f for f in master.faults())
            assert "heartbeat lost" in master.halt_log[0]["reason"]
        finally:
            stop.set()
            th.join(30)
    finally:
        master.shutdown()


def test_master_gone_mock_drives_quick_stop(bus, proc_manager):
    """Kill the canopen_driver process (the master) while enabled: every drive quick-stops (EMCY 0x8130)."""
    import can
    import canopen
    from hexaglide_drivers import cia402 as ds
    from hexaglide_drivers.config import eds_path
    spec, mock = bus
    over = ('"{cycle: {period: 0.01, max_missed_tpdo: 60}, drives: {heartbeat_period: 0.4, master_heartbeat_timeout: 1.5},'
            ' master: {sdo_timeout: 2.0, state_timeout: 20.0, boot_timeout: 20.0}}"')
    drv = proc_manager.start("hexaglide_drivers", "canopen_driver",
                             ros_args=params(**spec.mock_params(), autostart=True) + ["-p", f"overrides:={over}"])
    drv.wait_for_log(r"SYNC cycle running", timeout=90)
    sniff = _sniffer(spec)
    try:
        # wait for the drives to report OPERATION ENABLED in their TPDOs (statusword at bytes 4..5)
        seen = {}
        t_end = time.monotonic() + 30
        while len(seen) < 6 and time.monotonic() < t_end:
            msg = sniff.recv(0.5)
            if msg is not None and 0x181 <= msg.arbitration_id <= 0x186 and len(msg.data) >= 6:
                sw = int.from_bytes(msg.data[4:6], "little")
                if ds.decode_state(sw) == ds.OPERATION_ENABLED:
                    seen[msg.arbitration_id] = sw
        assert len(seen) == 6, f"not all drives enabled: {seen}"
        os.killpg(drv.pgid, signal.SIGKILL)
        drv.popen.wait(10)
        emcy = {}
        t_end = time.monotonic() + 30
        while len(emcy) < 6 and time.monotonic() < t_end:
            msg = sniff.recv(0.5)
            if msg is not None and 0x81 <= msg.arbitration_id <= 0x86:
                code = int.from_bytes(msg.data[0:2], "little")
                if code in (0x8130, 0x8700):
                    emcy.setdefault(msg.arbitration_id - 0x80, code)
        assert len(emcy) == 6, f"EMCY from {sorted(emcy)}"
    finally:
        sniff.shutdown()
    # ask the drives over SDO: all in QUICK STOP ACTIVE
    net = canopen.Network(_sniffer(spec))
    net.connect()
    try:
        states = []
        for nid in range(1, 7):
            node = canopen.RemoteNode(nid, str(eds_path()))
            net.add_node(node)
            node.sdo.RESPONSE_TIMEOUT = 3.0
            states.append(ds.decode_state(node.sdo[0x6041].raw))
        assert states == [ds.QUICK_STOP_ACTIVE] * 6, states
    finally:
        net.disconnect()


def test_driver_node_refuses_over_budget_config(bus, proc_manager):
    spec, mock = bus
    drv = proc_manager.start("hexaglide_drivers", "canopen_driver",
                             ros_args=params(**spec.mock_params(), autostart=True)
                             + ["-p", 'overrides:="{cycle: {period: 0.002}}"'])
    m = drv.wait_for_log(r"configure failed: bus load over budget[\s\S]*REFUSED", timeout=60)
    assert "RPDO2" in drv.log_text() and "kbit/s" in drv.log_text()
    assert m


def test_driver_node_joint_states_jog_services_diagnostics(bus, proc_manager):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger
    spec, mock = bus
    over = ('"{cycle: {period: 0.01, max_missed_tpdo: 60}, drives: {heartbeat_period: 0.4, master_heartbeat_timeout: 1.5},'
            ' master: {sdo_timeout: 2.0, state_timeout: 20.0, boot_timeout: 20.0}}"')
    drv = proc_manager.start("hexaglide_drivers", "canopen_driver",
                             ros_args=params(**spec.mock_params(), autostart=True, jog_velocity=0.05)
                             + ["-p", f"overrides:={over}"])
    drv.wait_for_log(r"SYNC cycle running", timeout=90)
    with RosTestNode() as rt:
        rt.subscribe_collect("/hexaglide/joint_states", JointState)
        rt.subscribe_collect("/diagnostics", DiagnosticArray)
        js = rt.wait_for_messages("/hexaglide/joint_states", 3, timeout=30)[-1]
        assert js.name == [f"slider_{i}" for i in range(1, 7)] and len(js.effort) == 6
        start = np.array(js.position)
        # jog slider_2 by +10 mm: the node ramps at jog_velocity; the feedback arrives there
        pub = rt.publisher("/hexaglide/canopen_driver/command", JointState)
        rt.wait_for_subscribers(pub)
        cmd = JointState(name=["slider_2"], position=[float(start[1] + 0.01)])
        pub.publish(cmd)
        rt.wait_for_messages("/hexaglide/joint_states", 1, timeout=30,
                             predicate=lambda m: abs(m.position[1] - (start[1] + 0.01)) < 5e-4)
        last = rt.messages("/hexaglide/joint_states")[-1]
        assert abs(last.position[0] - start[0]) < 5e-4            # the others held still
        # ros2_canopen-style per-drive interfaces: SDO read/write, NMT state (latched), reset refused while cycling
        from canopen_interfaces.srv import CORead, COWrite
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String
        sw = rt.call_service(CORead, "/hexaglide/canopen_driver/slider_1/sdo_read",
                             CORead.Request(index=0x6041, subindex=0), timeout=30)
        assert sw.success and sw.data & 0x6F == 0x27, hex(sw.data)          # statusword: OPERATION ENABLED
        few = rt.call_service(CORead, "/hexaglide/canopen_driver/slider_2/sdo_read",
                              CORead.Request(index=0x6065, subindex=0), timeout=30)
        assert few.success
        wr = rt.call_service(COWrite, "/hexaglide/canopen_driver/slider_2/sdo_write",
                             COWrite.Request(index=0x6065, subindex=0, data=few.data), timeout=30)
        assert wr.success
        bad = rt.call_service(CORead, "/hexaglide/canopen_driver/slider_2/sdo_read",
                              CORead.Request(index=0x5FFF, subindex=7), timeout=30)
        assert not bad.success                                             # SDO abort: no such object
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        rt.subscribe_collect("/hexaglide/canopen_driver/slider_3/nmt_state", String, latched)
        nmt = rt.wait_for_messages("/hexaglide/canopen_driver/slider_3/nmt_state", 1, timeout=30)
        assert nmt[-1].data == "OPERATIONAL"
        r = rt.call_service(Trigger, "/hexaglide/canopen_driver/slider_3/nmt_reset_node", timeout=30)
        assert not r.success and "deactivate first" in r.message
        # services: halt -> the bus diagnostic reports the halt; recover -> enabled again
        r = rt.call_service(Trigger, "/hexaglide/canopen_driver/halt", timeout=30)
        assert r.success, r.message
        rt.wait_for_messages("/diagnostics", 1, timeout=30, predicate=lambda a: any(
            s.name == "canopen_driver: bus" and s.message.startswith("halted") for s in a.status))
        r = rt.call_service(Trigger, "/hexaglide/canopen_driver/recover", timeout=60)
        assert r.success, r.message
        n_before = len(rt.messages("/diagnostics"))

        def bus_msgs():
            return [(s.message, [kv.value for kv in s.values if kv.key == "halt_reason"])
                    for a in rt.messages("/diagnostics")[n_before:] for s in a.status if s.name == "canopen_driver: bus"]
        def recovered():
            for a in rt.messages("/diagnostics")[n_before:]:
                if any(s.name == "canopen_driver: bus" and s.message == "ok" for s in a.status):
                    return a
            return None
        diag = wait_for(recovered, 30, 0.05, raise_on_timeout=False)
        assert diag is not None, f"bus diagnostics after recover: {bus_msgs()[-3:]}"
        drives = [s for s in diag.status if s.name.startswith("canopen_driver: slider_")]
        assert len(drives) == 6
        assert all(s.message == "OPERATION ENABLED" for s in drives), [s.message for s in drives]
        keys = {kv.key for kv in drives[0].values}
        assert {"emcy_history", "heartbeat_age_s", "nmt", "statusword"} <= keys
    assert drv.stop() is not None


def test_mixed_bus_second_drive_profile_over_the_real_bus(proc_manager, can_bus):
    """mock_drives with nodes 4-6 on the second drive profile (config/drive_profiles/ip_user_units.eds: IP only,
    micrometres, node guarding only) and the master in this process: configure, IP motion, halt, recover."""
    from hexaglide_drivers import cia402 as ds
    from hexaglide_drivers.master import CycleCommand, DriveMaster
    profile = ('"{drives: {eds: [hexaglide_drive.eds, hexaglide_drive.eds, hexaglide_drive.eds, '
               'drive_profiles/ip_user_units.eds, drive_profiles/ip_user_units.eds, drive_profiles/ip_user_units.eds]}, '
               'cycle: {mode: ip}, pdo: {rpdo: [[ip_data, controlword]], tpdo: [[position_actual, statusword]]}, '
               'mock: {sync_timeout: 1.0}}"')
    mock = proc_manager.start("hexaglide_drivers", "mock_drives",
                              ros_args=params(**can_bus.mock_params()) + ["-p", f"overrides:={profile}"])
    mock.wait_for_log(r"mock drives up", timeout=60)
    eds = ["hexaglide_drive.eds"] * 3 + ["drive_profiles/ip_user_units.eds"] * 3
    cfg = _master_cfg(can_bus, drives={"eds": eds}, cycle={"mode": "ip"},
                      pdo={"rpdo": [["ip_data", "controlword"]], "tpdo": [["position_actual", "statusword"]]})
    master = DriveMaster(cfg)
    try:
        master.configure()
        assert [ax.facts.error_control for ax in master.axes] == ["heartbeat"] * 3 + ["guarding"] * 3
        master.home()
        master.enable()
        start = {}

        def fn(fb, i):
            start.setdefault("p0", fb.position.copy())
            return CycleCommand(position=start["p0"] + 0.004 * min(1.0, i / 100))

        th, stop, log = run_cycles(master, fn, int(2.0 / PERIOD), daemon=True)
        th.join(120)
        assert not master.faults(), master.faults()
        np.testing.assert_allclose(log[-1].position - start["p0"], 0.004, atol=1e-3)
        th, stop, log = run_cycles(master, lambda fb, i: None, None, daemon=True)
        try:
            wait_for(lambda: len(log) > 20, 60)
            master.halt("test halt")
            want = [ds.QUICK_STOP_ACTIVE] * 3 + [ds.SWITCH_ON_DISABLED] * 3     # quick stop 6 here, 2 there
            wait_for(lambda: log[-1].state == want, 30)
            master.recover(timeout=30)
            wait_for(lambda: log[-1].all_enabled and not log[-1].halted, 30)
        finally:
            stop.set()
            th.join(30)
    finally:
        master.shutdown()
