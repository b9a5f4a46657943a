"""CiA 402 device state machine of one mock drive, walked from the tables of :mod:`hexaglide_drivers.cia402`.

Commands come from the controlword (``DEVICE_TRANSITIONS``); what a quick stop does is ``QUICK_STOP_OPTIONS``
[0x605A], what a fault does is ``FAULT_REACTION_OPTIONS`` [0x605E], what a lost connection (heartbeat, life
guarding, SYNC) does is ``ABORT_CONNECTION_OPTIONS`` [0x6007]. A stop (quick stop, fault reaction) is carried out
by the motion side (:class:`Motion`); the machine only asks whether it is done and then takes the automatic
transition (12 to SWITCH ON DISABLED for 0x605A = 0..4, 14 to FAULT). A stopping state is reported at least once:
it ends at a SYNC, or after ``min_stop_time`` without SYNC.
"""
from __future__ import annotations

from typing import Callable, Optional, Protocol

from .. import cia402 as ds

DEFAULT_QUICK_STOP_OPTION = 2       # CiA 402 default of 0x605A
DEFAULT_FAULT_REACTION = 2          # CiA 402 default of 0x605E
DEFAULT_ABORT_CONNECTION = 1        # CiA 402 default of 0x6007


class Motion(Protocol):
    """What the state machine asks of the axis it drives."""

    def start_stop(self, kind: str) -> None:
        """Begin stopping the axis the way ``kind`` (a cia402.STOP_* name) says."""

    def stop_done(self) -> bool:
        """The stop begun by start_stop is complete (the axis stands)."""


#: on_transition(old state, new state, transition number)
Listener = Callable[[str, str, int], None]


class DeviceStateMachine:
    """State, last controlword and the stop in progress of one drive."""

    def __init__(self, option: Callable[[int, int], int], motion: Motion, on_transition: Listener,
                 min_stop_time: float = 0.02):
        self.option = option                  # option(index, default) -> the option code the drive holds
        self.motion = motion
        self.on_transition = on_transition
        self.min_stop_time = min_stop_time
        self.state = ds.SWITCH_ON_DISABLED
        self.cw = 0
        self.stop_kind: Optional[str] = None  # the stop in progress (quick stop or fault reaction)
        self.stop_then: Optional[str] = None  # the state after it
        self._stop_since = 0.0
        self._stop_synced = False
        self.transitions: list[int] = []      # every transition taken (numbers), for tests and events

    # ------------------------------------------------------------------ queries
    @property
    def powered(self) -> bool:
        """The power stage is on (brake released): enabled, quick stopping or a fault reaction with a ramp."""
        return self.state in ds.POWERED_STATES and self.stop_kind != ds.STOP_DISABLE

    @property
    def quick_stop_option(self) -> int:
        return self.option(ds.QUICK_STOP_OPTION, DEFAULT_QUICK_STOP_OPTION)

    # ------------------------------------------------------------------ inputs
    def reset(self) -> None:
        """Application reset: NOT READY TO SWITCH ON -> SWITCH ON DISABLED (transitions 0, 1)."""
        self.state = ds.SWITCH_ON_DISABLED
        self.cw = 0
        self.stop_kind = self.stop_then = None

    def controlword(self, cw: int, now: float) -> None:
        """Apply a controlword: the command it carries, or the fault reset on a rising edge of bit 7."""
        prev, self.cw = self.cw, cw
        if self.state == ds.FAULT:
            if cw & ds.CW_FAULT_RESET and not prev & ds.CW_FAULT_RESET:
                self._go(15, ds.SWITCH_ON_DISABLED)
            return
        if self.state in (ds.FAULT_REACTION, ds.NOT_READY):
            return
        self.command(ds.command_of(cw), now)

    def command(self, cmd: str, now: float) -> None:
        """A device control command (cia402.command_of names) in the current state, per DEVICE_TRANSITIONS."""
        step = ds.DEVICE_TRANSITIONS.get((self.state, cmd))
        if step is None:
            return
        number, target = step
        if number == 11:
            kind, then = ds.QUICK_STOP_OPTIONS.get(self.quick_stop_option, (ds.STOP_QUICK, ds.SWITCH_ON_DISABLED))
            self._begin_stop(kind, then, now)
            self._go(11, ds.QUICK_STOP_ACTIVE)
            self.motion.start_stop(kind)
            if kind == ds.STOP_DISABLE:            # nothing to ramp: the power stage is off at once
                self._end_stop()
            return
        if number == 16 and self.stop_then != ds.QUICK_STOP_ACTIVE:
            return                                 # 0x605A = 0..4: QUICK STOP ACTIVE only ends by itself
        if self.state == ds.QUICK_STOP_ACTIVE:
            self.stop_kind = self.stop_then = None
        self._go(number, target)
        if number == 3 and cmd == "enable_operation":
            self._go(4, ds.OPERATION_ENABLED)

    def fault(self, now: float) -> bool:
        """An internal fault: FAULT REACTION ACTIVE (13) with the 0x605E reaction; False when already faulted."""
        if self.state in (ds.FAULT, ds.FAULT_REACTION):
            return False
        option = self.option(ds.FAULT_REACTION_OPTION, DEFAULT_FAULT_REACTION)
        kind = ds.FAULT_REACTION_OPTIONS.get(option, ds.STOP_QUICK) if self.powered else ds.STOP_DISABLE
        self._begin_stop(kind, ds.FAULT, now)
        self._go(13, ds.FAULT_REACTION)
        self.motion.start_stop(kind)
        return True

    def abort_connection(self, now: float) -> str:
        """A lost connection (heartbeat, life guarding, SYNC): the 0x6007 reaction; returns its name."""
        reaction = ds.ABORT_CONNECTION_OPTIONS.get(self.option(ds.ABORT_CONNECTION_OPTION, DEFAULT_ABORT_CONNECTION),
                                                   ds.ABORT_FAULT)
        if reaction == ds.ABORT_FAULT:
            self.fault(now)
        elif reaction == ds.ABORT_DISABLE_VOLTAGE:
            self.command("disable_voltage", now)
        elif reaction == ds.ABORT_QUICK_STOP:
            self.command("quick_stop", now)
        return reaction

    def poll(self, now: float, at_sync: bool) -> None:
        """Automatic transitions: the end of a stop (12 / 14) once the motion reports it done."""
        if self.stop_kind is None:
            return
        self._stop_synced |= at_sync
        if not (self._stop_synced or now - self._stop_since >= self.min_stop_time):
            return
        if not self.motion.stop_done():
            return
        if self.state == ds.FAULT_REACTION:
            self._end_stop()
        elif self.state == ds.QUICK_STOP_ACTIVE and self.stop_then == ds.SWITCH_ON_DISABLED:
            self._end_stop()

    # ------------------------------------------------------------------ internals
    def _begin_stop(self, kind: str, then: str, now: float) -> None:
        self.stop_kind, self.stop_then = kind, then
        self._stop_since, self._stop_synced = now, False

    def _end_stop(self) -> None:
        then = self.stop_then
        self.stop_kind = self.stop_then = None
        if then == ds.FAULT:
            self._go(14, ds.FAULT)
        elif then == ds.SWITCH_ON_DISABLED:
            self._go(12, ds.SWITCH_ON_DISABLED)
        else:
            self.stop_then = then                   # stays in QUICK STOP ACTIVE, holding

    def _go(self, number: int, target: str) -> None:
        old, self.state = self.state, target
        self.transitions.append(number)
        self.on_transition(old, target, number)
