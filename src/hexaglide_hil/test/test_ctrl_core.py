"""The real-time core (hexaglide_hil.control.core.Core) driven through its shared-memory channels, in-process.

The test plays the controller adapter: it beats, sends commands, writes prepared setpoints and reads the replies,
the status and every cycle's record; the drives are the mock drives on an in-process virtual bus. Behaviour only
(states, replies, limits), never wall-clock timing.
"""
from __future__ import annotations

import itertools
import logging
import threading
import time

import numpy as np
import pytest

from hexaglide_drivers.config import load_drive_config
from hexaglide_drivers.master import DriveMaster
from hexaglide_drivers.mock_drives import MockDriveSet
from hexaglide_drivers.rt_process import EXIT_PEER_LOST
from hexaglide_drivers.shm import SharedRegion
from hexaglide_hil.control import channels as ch
from hexaglide_hil.control.controller import Controller
from hexaglide_hil.control.controller_config import ControllerConfig
from hexaglide_hil.control.core import Core, SyncClock
from hexaglide_hil.control.setpoints import SetpointValidator, pack_setpoint, setpoint_capacity
from hexaglide_hil.control.supervisor import Setpoint, Supervisor
from hexaglide_kinematics import load_robot

logging.getLogger("canopen").setLevel(logging.WARNING)
_chan = itertools.count()
AMP, W = 0.02, 2 * np.pi * 0.5


class Adapter:
    """The adapter's side of the channels (what controller_node does, without ROS)."""

    def __init__(self, region, robot, cfg, dt):
        self.region = region
        self.robot = robot
        self.validator = SetpointValidator(robot, Supervisor(robot, cfg.slider_limits(robot), cfg.supervisor, dt),
                                           cfg, time.time)
        self.buf = np.zeros(setpoint_capacity())
        self.cid = 0
        self.replies: dict[int, tuple[bool, str]] = {}
        self.records: list[np.ndarray] = []
        self.beating = True
        self.streaming = False
        self.t0 = time.time()
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._loop, daemon=True)
        self._th.start()

    def _loop(self):
        msg = 0
        while not self._stop.wait(0.01):
            if self.beating:
                self.region["parent_beat"].tick()
            for cid, ok, text in ch.pop_replies(self.region["replies"]):
                self.replies[cid] = (ok, text)
            rows = self.region["records"].pop()
            if rows.shape[0]:
                self.records.append(rows)
            if self.streaming:
                now = time.time()
                t = now + np.arange(21) * 0.01
                p = np.tile(self.robot.home_pose, (t.shape[0], 1))
                tw, ac = np.zeros_like(p), np.zeros_like(p)
                p[:, 0] += AMP * np.sin(W * (t - self.t0))
                tw[:, 0] = AMP * W * np.cos(W * (t - self.t0))
                ac[:, 0] = -AMP * W * W * np.sin(W * (t - self.t0))
                v = self.validator.validate(Setpoint(now, "hexaglide_base", t, p, tw, ac, now, "trajectory",
                                                     published=now))
                if v.ok:
                    msg += 1
                    self.region["setpoint"].write(pack_setpoint(v.setpoint, self.validator.feedforward, msg, self.buf))

    def call(self, name: str, timeout: float = 30.0) -> tuple[bool, str]:
        self.cid += 1
        cid = self.cid
        assert self.region["commands"].push(np.array([cid, ch.COMMAND_CODE[name], 0.0, 0.0]))
        t_end = time.monotonic() + timeout
        while cid not in self.replies:
            assert time.monotonic() < t_end, f"no reply to {name}"
            time.sleep(0.01)
        return self.replies[cid]

    def status(self) -> dict:
        buf = np.zeros(ch.STATUS_SIZE)
        n, _ = self.region["status"].read(buf)
        return ch.status_dict(buf) if n == ch.STATUS_SIZE else {}

    def wait_homed(self, timeout: float = 60.0) -> None:
        t_end = time.monotonic() + timeout
        while not self.status().get("homed"):
            assert time.monotonic() < t_end
            time.sleep(0.05)

    def wait_state(self, state: str, timeout: float = 30.0) -> None:
        t_end = time.monotonic() + timeout
        while self.status().get("state") != state:
            if time.monotonic() > t_end:
                buf = np.zeros(ch.TEXT_CAPACITY)
                raise AssertionError(f"state {self.status().get('state')} instead of {state}; "
                                     f"setpoints {self.validator.supervisor.counters} "
                                     f"({self.validator.supervisor.last_reason}); core: "
                                     f"{ch.read_text(self.region['status_text'], buf)}")
            time.sleep(0.02)

    def close(self):
        self._stop.set()
        self._th.join(2)


@pytest.fixture
def core_rig(tmp_path):
    over = {"bus": {"interface": "virtual", "channel": f"hexaglide_core_{next(_chan)}"},
            "cycle": {"period": 0.01, "max_missed_tpdo": 25, "realtime_priority": 0},
            "drives": {"heartbeat_period": 0.8, "master_heartbeat_timeout": 5.0},
            "master": {"sdo_timeout": 2.0, "state_timeout": 20.0},
            "mock": {"mechanism": "rigid", "sync_timeout": 1.0}}
    dcfg = load_drive_config(overrides=over)
    robot = load_robot()
    cfg = ControllerConfig(feedforward="none")
    region = SharedRegion.create(ch.core_layout(), directory=tmp_path)
    mock = MockDriveSet(dcfg)
    mock.start()
    master = DriveMaster(dcfg)
    clock = SyncClock()                      # as core.main: the controller's time is the cycle's SYNC time
    ctl = Controller(robot, cfg, dcfg.cycle_period, clock=clock)
    core = Core(region, ctl, master, park_timeout=10.0, adapter_timeout=0.5, clock=clock)
    adapter = Adapter(region, robot, cfg, dcfg.cycle_period)
    result = {}

    def serve():
        result["code"] = core.serve() if core.boot(0.2) else core.exit_code
    th = threading.Thread(target=serve, daemon=True)
    th.start()
    yield adapter, core, mock, th, result, robot
    adapter.close()
    core.request_terminate("test teardown")
    th.join(30)
    master.shutdown()
    mock.stop()
    region.unlink()


def test_commands_setpoints_records_and_shutdown(core_rig):
    adapter, core, mock, th, result, robot = core_rig
    period = core.master.cfg.cycle_period
    adapter.wait_homed()
    ok, msg = adapter.call("arm")
    assert ok, msg
    adapter.wait_state("waiting")
    adapter.streaming = True
    adapter.wait_state("tracking")
    time.sleep(1.0)
    ok, msg = adapter.call("estop")
    assert ok and "quick stop" in msg
    adapter.wait_state("estop")
    assert not adapter.call("arm")[0]                         # no arming before recover
    assert adapter.call("recover")[0]
    assert adapter.call("arm")[0]
    adapter.wait_state("tracking")
    ok, msg = adapter.call("shutdown")                        # soft park, disable, stop
    assert ok, msg
    th.join(30)
    assert result["code"] == 0
    assert all(s == "READY TO SWITCH ON" for s in mock.snapshot()["states"])
    recs = ch.Records(np.concatenate(adapter.records))
    cycles = recs.col("cycle")
    assert np.all(np.diff(cycles) == 1)                       # every cycle's record, none lost
    # the controller's clock is the SYNC grid (the deadlines), not the moment the cycle ran: its times step by
    # exactly one period (plus the deadlines a stall dropped), whatever the wake-up jitter
    # (a homing that stops the cycle restarts the grid: only consecutive deadlines are compared)
    steps = np.diff(recs.col("t")) - period * (1.0 + recs.col("skipped")[1:])
    consecutive = np.abs(steps) < 0.5 * period
    assert consecutive.mean() > 0.99
    assert np.abs(steps[consecutive]).max() < 1e-4, np.abs(steps[consecutive]).max()
    lam = recs.vec("lam_cmd")
    assert np.all(lam >= robot.lam_min) and np.all(lam <= robot.lam_max)
    assert np.abs(recs.vec("lam_meas")[-1] - robot.ik(robot.home_pose)).max() < 2e-3   # parked at home


def test_adapter_silent_core_parks_and_exits(core_rig):
    adapter, core, mock, th, result, robot = core_rig
    adapter.wait_homed()
    assert adapter.call("arm")[0]
    adapter.streaming = True
    adapter.wait_state("tracking")
    adapter.streaming = False
    adapter.beating = False                                   # the adapter "dies"
    th.join(40)
    assert not th.is_alive()
    assert result["code"] == EXIT_PEER_LOST
    assert "silent" in core.peer_lost
    assert all(s == "READY TO SWITCH ON" for s in mock.snapshot()["states"])
