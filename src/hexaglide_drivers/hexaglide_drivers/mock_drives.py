"""Six mock CiA 402 servo drives on one CAN bus, driving the coupled slider plant.

Each drive is a :class:`~hexaglide_drivers.firmware.drive.DriveFirmware` on the object dictionary of its own
EDS/DCF (``drives.eds``). This module owns what the six share: the bus and the dispatch of its frames, the SYNC
schedule, the interpolator, the plant and its integration, the following-error monitor, fault injection and the
snapshot. One thread serves everything (:meth:`MockDriveSet.serve`); nothing else in the process touches the bus.

Timing on each SYNC: (1) the plant has already been integrated up to this SYNC (catch up if the SYNC is late),
(2) synchronous TPDOs go out with that state, (3) the synchronous RPDOs received before this SYNC are applied,
(4) the interpolator starts a new segment and the plant is integrated one interpolation period ahead. So a TPDO
always reports the state after the previous period's integration. Every drive's handlers run isolated: an
exception in one drive's firmware is logged and reported by that drive (EMCY 0x6100), the others go on. Asynchronous RPDOs (254 / 255) act on
reception; event TPDOs (254 / 255) go out on a change of their data or their event timer.
"""
from __future__ import annotations

import logging
import math
import os
import threading
import time
from fractions import Fraction
from typing import Callable, Optional

import can
import canopen
import numpy as np

from . import cia301 as co
from . import cia402 as ds
from .config import DriveConfig
from .firmware.comm import CONDITION
from .firmware.drive import DriveFirmware
from .firmware.motion import RAMP_KINDS, Interpolator
from .plant import PlantError, PlantParams, SliderPlant
from .transport import open_bus

log = logging.getLogger("hexaglide_drivers.mock")

FAULT_KINDS = ("emcy", "overcurrent", "glitch", "silent", "stop_heartbeat", "clear")
TIMER_TICK = 0.005              # [s] error control, watchdogs, event TPDOs and the free-running plant
SERIAL_BASE = 0x48470000        # serial number of node n: SERIAL_BASE + n (unless mock.serial_numbers)
HOLD_STOP_TIME = 1.0            # [s] a hold stop (current limit) counts as done after this at the latest
STANDSTILL = 1e-3               # [m/s]


class _AxisPort:
    """Axis ``k`` of the set as its drive sees it (firmware.drive.AxisPort)."""

    def __init__(self, drives: "MockDriveSet", k: int):
        self.s = drives
        self.k = k

    def x(self) -> float:
        return float(self.s.plant.xm[self.k])

    def v(self) -> float:
        return float(self.s.plant.vm[self.k])

    def force(self) -> float:
        """Torque actual (0x6077) as a force: the motor force averaged over the last SYNC period (plant.py)."""
        return float(self.s.plant.force_mean[self.k])

    def reference(self) -> float:
        return float(self.s.motion.position(self.s.plant.t)[self.k])

    def target(self) -> float:
        return float(self.s.motion.b[self.k])

    def start_stop(self, kind: str) -> None:
        s, k = self.s, self.k
        s.motion.start_stop(k, s.plant.t, kind, s.drives[k].units.stop_deceleration(kind))
        s.v_off[k] = s.f_off[k] = 0.0

    def stop_done(self) -> bool:
        s, k = self.s, self.k
        m = s.motion
        if not m.stopping[k]:
            return True
        if s.drives[k].sm.stop_kind in RAMP_KINDS:
            return s.plant.t >= m.ramp_end(k)
        return abs(s.plant.vm[k]) < STANDSTILL or s.plant.t - m.stop_t[k] > HOLD_STOP_TIME

    def hold(self) -> None:
        s, k = self.s, self.k
        x = float(s.plant.xm[k])
        s.motion.hold(k, x)
        s.v_off[k] = s.f_off[k] = 0.0
        if k < len(s.drives):
            d = s.drives[k]
            d.target = int(round(d.units.position(x)))

    def enabled(self, after_quick_stop: bool) -> None:
        s, k = self.s, self.k
        self.hold()
        if not after_quick_stop:
            # brake release with load compensation: the current loop starts at the belt force
            s.plant.integ[k] = s.params.k_belt[k] * (s.plant.xm[k] - s.plant.lam[k])
            s.drives[k].fe_time = 0.0


class MockDriveSet:
    """The six mock drives and their plant on one bus. ``start()`` announces them (boot-up)."""

    def __init__(self, cfg: DriveConfig, robot=None, aero: Optional[Callable] = None,
                 bus: can.BusABC | None = None, rt_priority: int = 0):
        self.cfg = cfg
        self.rt_priority = rt_priority      # >0: SCHED_FIFO for the thread that serves the bus
        self.sync_hook: Optional[Callable[[], None]] = None   # called after every SYNC (firmware thread)
        self.tick_hook: Optional[Callable[[], None]] = None   # called every TIMER_TICK (firmware thread)
        self.bus_error = ""
        self.n = cfg.n
        self.params = PlantParams.from_config(cfg)
        if robot is None:
            from hexaglide_kinematics import load_robot
            robot = load_robot(self.params.robot_config)
        self.robot = robot
        self.plant = SliderPlant(self.params, robot, aero)
        self.lock = threading.RLock()
        self.network = canopen.Network(bus)         # the send path of the drives' SDO servers
        self.events: list[str] = []
        self.motion = Interpolator(self.plant.xm.copy(), cfg.cycle_period, self.params.vff)
        self.v_off = np.zeros(self.n)               # velocity / force offsets of the current segment [m/s, N]
        self.f_off = np.zeros(self.n)
        self.sync_count = 0
        self.last_sync: Optional[float] = None
        self.plant_wall = time.monotonic()         # wall time up to which the plant is integrated
        self.plant_error: Optional[str] = None
        self.quick_stop_sync: dict[int, int] = {}  # axis -> SYNC count at which it entered QUICK STOP ACTIVE
        self.overruns = 0                          # SYNCs at which the plant could not keep up with wall time
        self.time_dropped = 0.0                    # simulated time dropped by those overruns [s]
        sc = cfg.scaling
        serials = cfg.mock.get("serial_numbers") or [SERIAL_BASE + nid for nid in cfg.node_ids]
        self.drives: list[DriveFirmware] = []
        for k, nid in enumerate(cfg.node_ids):
            d = DriveFirmware(k, nid, cfg.eds[k], float(sc.inc_per_m[k]), float(self.params.encoder_offset[k]),
                              float(sc.newton_per_permille[k]), self._send, _AxisPort(self, k),
                              sync_floor=self.params.sync_timeout, clock=time.monotonic, events=self.events)
            gear = Fraction(float(sc.gear_ratio[k])).limit_denominator(1000)
            d.fix_objects(serial=int(serials[k]), counts_per_rev=int(sc.counts_per_rev[k]),
                          gear=(gear.numerator, gear.denominator),
                          rated_torque_mnm=int(round(sc.rated_torque[k] * 1000)),
                          fe_timeout_ms=int(round(self.params.following_error_timeout * 1000)))
            d.listeners.append(self._on_transition)
            d.routing_changed = self._routing_changed
            self.network.add_node(d.store.node)
            self.drives.append(d)
        self._routes: dict[int, Callable[[bytes, float], None]] = {}
        self._routes_dirty = True
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._connected = False
        self._bus = bus
        self._own_bus = False

    # ------------------------------------------------------------------ lifecycle
    def start(self, thread: bool = True) -> None:
        """Open the bus, announce the drives (boot-up) and, with ``thread``, serve the bus from a thread.

        Without ``thread`` the caller serves the bus itself with :meth:`serve` (the mock's own process).
        """
        if self._bus is None:
            self._bus = open_bus(self.cfg.bus)
            self._own_bus = True
        self.network.bus = self._bus
        self._connected = True
        self.plant_wall = time.monotonic()
        with self.lock:
            for d in self.drives:
                d.reset(communication_only=False)
        if thread:
            self._thread = threading.Thread(target=self.serve, name="mock-drives", daemon=True)
            self._thread.start()
        log.info("mock drives up: nodes %s on %s", self.cfg.node_ids, self.cfg.bus.describe())

    def serve(self) -> None:
        """The drives' firmware loop until :meth:`stop`: one thread receives every frame, answers SYNC, SDO,
        NMT and node guarding, sends heartbeats and event TPDOs and runs the watchdogs."""
        if self.rt_priority > 0:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.rt_priority))
                log.info("mock drives thread runs SCHED_FIFO priority %d", self.rt_priority)
            except (OSError, AttributeError) as e:
                log.warning("SCHED_FIFO not available (%s)", e)
        bus = self._bus
        next_tick = time.monotonic()
        while not self._stop.is_set():
            wait = next_tick - time.monotonic()
            try:
                msg = bus.recv(max(0.0, wait))
                while msg is not None:
                    if not msg.is_error_frame:
                        try:
                            self.handle(msg)
                        except Exception as e:  # noqa: BLE001 - a bad frame must not stop the drives
                            log.exception("frame 0x%X: %s", msg.arbitration_id, e)
                    msg = bus.recv(0.0)
            except (can.CanError, OSError) as e:
                if self._stop.is_set():
                    break
                self.bus_error = str(e)
                time.sleep(0.01)
            now = time.monotonic()
            if now >= next_tick:
                self._timer_tick(now)
                if self.tick_hook is not None:
                    self.tick_hook()
                next_tick = max(next_tick + TIMER_TICK, now)

    def request_stop(self) -> None:
        """Make :meth:`serve` return (from any thread or a signal handler)."""
        self._stop.set()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        if self._connected and self._own_bus:
            try:
                self._bus.shutdown()
            except Exception:  # noqa: BLE001
                pass
        self._connected = False

    def _send(self, cob: int, data: bytes) -> None:
        try:
            self.network.send_message(cob, data)
        except Exception as e:  # noqa: BLE001
            log.debug("send 0x%X failed: %s", cob, e)

    # ------------------------------------------------------------------ frames
    def handle(self, msg: can.Message) -> None:
        """One received frame (dispatch by COB-ID to the drives that listen to it)."""
        cid = msg.arbitration_id
        now = time.monotonic()
        with self.lock:
            if msg.is_remote_frame:
                if co.ERROR_CONTROL_BASE < cid < co.ERROR_CONTROL_BASE + 0x80:
                    for d in self.drives:
                        if d.node_id == cid - co.ERROR_CONTROL_BASE:
                            _isolated(d, d.on_guard_request, now)
                return
            data = bytes(msg.data)
            if cid == co.NMT_COB:
                if len(data) >= 2:
                    for d in self.drives:
                        if data[1] in (0, d.node_id):
                            _isolated(d, d.on_nmt, data[0])
                return
            if co.ERROR_CONTROL_BASE < cid < co.ERROR_CONTROL_BASE + 0x80:
                for d in self.drives:
                    _isolated(d, d.on_heartbeat, cid - co.ERROR_CONTROL_BASE, now)
                return
            if self._routes_dirty:
                self._build_routes()
            route = self._routes.get(cid)
            if route is not None:
                route(data, now)

    def _routing_changed(self) -> None:
        self._routes_dirty = True

    def _build_routes(self) -> None:
        routes: dict[int, list] = {}
        syncs = set()
        for d in self.drives:
            routes.setdefault(co.SDO_RX_BASE + d.node_id, []).append(
                lambda data, now, d=d: _isolated(d, d.on_sdo, data))
            for ch in d.rpdo:
                if ch.valid:
                    routes.setdefault(ch.cob_id, []).append(
                        lambda data, now, d=d, ch=ch: _isolated(d, d.on_rpdo, ch, data, now))
            syncs.add(d.sync_cob())
        for cob in syncs:
            routes.setdefault(cob, []).insert(0, lambda data, now, cob=cob: self._on_sync(cob, now))
        self._routes = {cob: (fs[0] if len(fs) == 1 else _fan_out(fs)) for cob, fs in routes.items()}
        self._routes_dirty = False

    # ------------------------------------------------------------------ SYNC
    def _on_sync(self, cob: int, now: float) -> None:
        self.sync_count += 1
        self.last_sync = now
        T = float(np.min(self.motion.period))
        # (1) catch up when this SYNC is late (the drives held their last targets meanwhile); at most one period
        # per SYNC - an overloaded mock drops simulated time (counted) instead of spiralling behind
        late = now - self.plant_wall
        if late > 0.5 * T:
            step = min(late, T)
            self._integrate(step)
            self.plant_wall += step
            if now - self.plant_wall > 0.5 * T:
                self.overruns += 1
                self.time_dropped += now - self.plant_wall
                self.plant_wall = now
        synced = [d for d in self.drives if d.sync_cob() == cob]
        for d in synced:                               # (2) TPDOs with the state after the last integration
            _isolated(d, d.sync_tpdos)
        for d in synced:                               # (3) the RPDOs received before this SYNC
            _isolated(d, d.sync_latch, now)
        self._new_segment()                            # (4) one period ahead
        T = float(np.min(self.motion.period))
        ahead = min(max(now + T - self.plant_wall, 0.5 * T), T)
        self._integrate(ahead)
        self.plant_wall += ahead
        self._check_following_error(T)
        if self.sync_hook is not None:
            self.sync_hook()

    def _new_segment(self) -> None:
        n = self.n
        targets = np.full(n, np.nan)
        periods = np.empty(n)
        for d in self.drives:
            k = d.k
            periods[k] = d.units.interpolation_period(self.cfg.cycle_period)
            vmax = d.store.get(ds.MAX_PROFILE_VELOCITY, 0, 0)
            if vmax > 0:
                self.plant.vmax[k] = abs(d.units.velocity_mps(vmax))
            self.v_off[k] = self.f_off[k] = 0.0
            d.limit_active = False
            if d.state != ds.OPERATION_ENABLED or self.motion.stopping[k]:
                continue
            if d.mode == ds.MODE_CSP or (d.mode == ds.MODE_IP and d.cw & ds.CW_BIT4):
                tgt = d.target
                lo, hi = d.store.get(ds.SOFTWARE_LIMITS, 1), d.store.get(ds.SOFTWARE_LIMITS, 2)
                if lo is not None and hi is not None and lo < hi and not lo <= tgt <= hi:
                    tgt = min(max(tgt, lo), hi)
                    d.limit_active = True
                targets[k] = d.units.metres(tgt)
                if d.mode == ds.MODE_CSP:
                    self.v_off[k] = d.units.velocity_mps(d.vel_off)
                    self.f_off[k] = d.trq_off * d.n_per_pm
        self.motion.new_segment(self.plant.t, targets, periods)

    def _integrate(self, dt: float) -> None:
        if dt <= 0 or self.plant_error is not None:
            return
        powered = np.array([d.sm.powered for d in self.drives])
        if not powered.any() and self.plant.at_rest():
            self.plant.t += dt                    # all brakes closed and nothing moving: nothing to integrate
            return
        nsub = max(1, int(math.ceil(dt / self.params.substep - 1e-9)))
        t = self.plant.t + dt * np.arange(1, nsub + 1) / nsub
        x_ref, v_ff = self.motion.at(t)
        try:
            self.plant.step(dt, x_ref, v_ff, self.v_off, self.f_off, powered)
        except PlantError as e:
            self.plant_error = str(e)
            log.error("plant: %s - all drives fault", e)
            for d in self.drives:
                d.fault(ds.EMCY_DEVICE_HARDWARE, f"mechanism: {e}")

    def _check_following_error(self, dt: float) -> None:
        x_now = None
        for d in self.drives:
            k = d.k
            if d.state != ds.OPERATION_ENABLED or d.mode == ds.MODE_HOMING:
                d.fe_time = 0.0
                d.fe_active = False
                continue
            if x_now is None:
                x_now = self.motion.position(self.plant.t)
            err = abs(x_now[k] - self.plant.xm[k])
            window = d.units.length_m(d.store.get(ds.FOLLOWING_ERROR_WINDOW, 0, 0))
            if window > 0 and err > window:
                d.fe_active = True
                d.fe_time += dt
                if d.fe_time >= d.store.get(ds.FOLLOWING_ERROR_TIMEOUT, 0, 0) / 1000.0:
                    d.fault(ds.EMCY_FOLLOWING_ERROR, f"following error {err * 1e3:.2f} mm > window")
            else:
                d.fe_active = False
                d.fe_time = 0.0

    def _on_transition(self, d: DriveFirmware, old: str, new: str, number: int) -> None:
        if new == ds.QUICK_STOP_ACTIVE:
            self.quick_stop_sync[d.k] = self.sync_count

    # ------------------------------------------------------------------ timer: error control, free run
    def _timer_tick(self, now: float) -> None:
        with self.lock:
            for d in self.drives:
                _isolated(d, d.tick, now)
            # free run: no SYNC -> keep the plant moving in wall-clock time; at most two periods per tick (an
            # overloaded mock drops simulated time instead, counted)
            T = float(np.min(self.motion.period))
            lag = now - self.plant_wall
            if lag > 2.0 * T and (self.last_sync is None or now - self.last_sync > 2.0 * T):
                self.motion.new_segment(self.plant.t, np.full(self.n, np.nan), self.motion.period.copy())
                todo = min(lag, 2.0 * T)
                self.time_dropped += lag - todo
                while todo > 1e-6:
                    step = min(todo, T)
                    self._integrate(step)
                    todo -= step
                self.plant_wall = now

    # ------------------------------------------------------------------ fault injection
    def inject(self, kind: str, axis: int | None = None, value: float | None = None) -> str:
        """Inject a fault on ``axis`` (0-based): emcy [code], overcurrent, glitch [m], silent, stop_heartbeat, clear."""
        if kind not in FAULT_KINDS:
            raise ValueError(f"fault kind {kind!r}: expected one of {FAULT_KINDS}")
        if kind != "clear" and (axis is None or not 0 <= axis < self.n):
            raise ValueError(f"fault {kind}: expected an axis 0..{self.n - 1}, got {axis!r}")
        with self.lock:
            targets = self.drives if axis is None else [self.drives[axis]]
            d = targets[0]
            if kind == "emcy":
                code = int(value) if value is not None else ds.EMCY_DEVICE_HARDWARE
                d.fault(code, f"injected EMCY 0x{code:04X}")
            elif kind == "overcurrent":
                d.fault(ds.EMCY_OVER_CURRENT, "injected over current")
            elif kind == "glitch":
                dx = 0.05 if value is None else float(value)
                d.glitch_inc = int(round(dx * d.units.inc_per_m))
            elif kind == "silent":
                d.silent = True
            elif kind == "stop_heartbeat":
                d.no_heartbeat = True
            elif kind == "clear":
                for t in targets:
                    t.silent = t.no_heartbeat = False
                    t.glitch_inc = 0
        msg = f"injected {kind} on {'all' if axis is None else self.drives[axis].name}" + (
            f" ({value})" if value is not None else "")
        self.events.append(msg)
        log.warning("%s", msg)
        return msg

    # ------------------------------------------------------------------ observation
    def snapshot(self) -> dict:
        with self.lock:
            p = self.plant
            return {"t": p.t, "lam": p.lam.copy(), "lamd": p.lamd.copy(), "xm": p.xm.copy(), "force": p.force.copy(),
                    "tau": p.tau.copy(), "pose": p.pose.copy(), "twist": p.twist.copy(), "accel": p.accel.copy(),
                    "states": [d.state for d in self.drives], "nmt": [d.nmt for d in self.drives],
                    "sync_count": self.sync_count, "plant_error": self.plant_error,
                    "error_codes": [d.error_code for d in self.drives]}


def _isolated(d: DriveFirmware, fn: Callable, *args) -> None:
    """Run one drive's handler; an exception stays with that drive (logged, EMCY 0x6100 internal software) and
    never stops the others."""
    try:
        fn(*args)
    except Exception as e:  # noqa: BLE001
        log.exception("%s: firmware error in %s: %s", d.name, getattr(fn, "__name__", fn), e)
        d.emcy.raise_error(co.EMCY_INTERNAL_SOFTWARE, CONDITION)


def _fan_out(handlers: list) -> Callable[[bytes, float], None]:
    def call(data: bytes, now: float) -> None:
        for h in handlers:
            h(data, now)
    return call
