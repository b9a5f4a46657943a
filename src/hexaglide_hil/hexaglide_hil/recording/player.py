"""Playback timing of `replay`: bag time <-> wall time for a player that pauses, resumes, steps, loops and changes
rate, as ``ros2 bag play`` does. No ROS here: the caller passes a ``publish`` function.

Message k (log time t_k) is due at ``anchor_wall + (t_k - anchor_bag) / rate`` (steady clock). Every change of
state (pause, resume, rate, a step, a new loop pass) re-anchors at the current bag position, so playback continues
from where it was; while paused the bag time stands still. All requests are thread-safe (services and the
keyboard run in other threads) and wake the waiting player at once.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Optional


@dataclass
class PlayerStats:
    """What was played: counts per topic, passes, and the lateness of every timed (not stepped) message."""

    published: int = 0
    stepped: int = 0
    loops: int = 0
    lateness: list[float] = field(default_factory=list)    # s, actual - scheduled publish time
    per_topic: dict[str, int] = field(default_factory=dict)

    def summary(self) -> str:
        import numpy as np
        if not self.published:
            return 'replay: no messages published'
        text = (f'replay: {self.published} messages on {len(self.per_topic)} topics, {self.loops} pass(es)'
                + (f', {self.stepped} stepped' if self.stepped else ''))
        if self.lateness:
            lat = np.asarray(self.lateness) * 1e3
            text += (f'; lateness p50 {np.percentile(lat, 50):.2f} ms, p99 {np.percentile(lat, 99):.2f} ms, '
                     f'max {lat.max():.2f} ms')
        return text


class PlaybackClock:
    """Bag time of a pausable, rate-changeable playback (steady clock underneath)."""

    def __init__(self, start_ns: int, rate: float = 1.0, paused: bool = False,
                 monotonic: Callable[[], float] = time.monotonic):
        if rate <= 0:
            raise ValueError(f'rate: expected > 0, got {rate}')
        self.cond = threading.Condition()
        self._mono = monotonic
        self.rate = float(rate)
        self.paused = paused
        self._anchor_bag = int(start_ns)
        self._anchor_wall = math.inf     # until start(): the bag time waits at start_ns
        self.generation = 0             # bumped on every re-anchoring (waiters recompute their targets)

    def _now_bag_locked(self) -> int:
        # (before the anchor, e.g. during the start delay, the bag time waits at the anchor)
        elapsed = self._mono() - self._anchor_wall
        if self.paused or elapsed <= 0:
            return self._anchor_bag
        return self._anchor_bag + int(elapsed * self.rate * 1e9)

    def now(self) -> int:
        """Current bag time [ns] (frozen while paused)."""
        with self.cond:
            return self._now_bag_locked()

    def wall_of(self, bag_ns: int) -> float:
        """Steady-clock time at which bag time `bag_ns` is due (while playing)."""
        with self.cond:
            return self._anchor_wall + (bag_ns - self._anchor_bag) / 1e9 / self.rate

    def due_ns(self, bag_ns: int) -> int:
        """Steady-clock time [ns] at which bag time `bag_ns` is due, in integer arithmetic (re-stamping keeps the
        recorded spacing to the nanosecond)."""
        with self.cond:
            return int(round(self._anchor_wall * 1e9)) + int(round((bag_ns - self._anchor_bag) / self.rate))

    def _reanchor_locked(self, bag_ns: Optional[int] = None, wall: Optional[float] = None) -> None:
        self._anchor_bag = self._now_bag_locked() if bag_ns is None else int(bag_ns)
        self._anchor_wall = self._mono() if wall is None else wall
        self.generation += 1
        self.cond.notify_all()

    def start(self, bag_ns: int, wall: Optional[float] = None) -> None:
        """Bag time `bag_ns` is now (or at steady time `wall`)."""
        with self.cond:
            self._reanchor_locked(bag_ns, wall)

    def continue_at(self, bag_ns: int, from_bag_ns: int) -> None:
        """Loop: continue at `bag_ns` exactly when `from_bag_ns` would have been due (no gap, no jump)."""
        with self.cond:
            due = self._anchor_wall + (from_bag_ns - self._anchor_bag) / 1e9 / self.rate
            self._reanchor_locked(bag_ns, due if not self.paused else None)

    def set_paused(self, paused: bool) -> bool:
        """Returns True if the state changed."""
        with self.cond:
            if self.paused == paused:
                return False
            self._reanchor_locked()          # (freezes at / continues from the current bag time)
            self.paused = paused
            return True

    def toggle(self) -> bool:
        """Toggle pause; returns the new paused state."""
        with self.cond:
            self.set_paused(not self.paused)
            return self.paused

    def set_rate(self, rate: float) -> None:
        if not rate > 0:
            raise ValueError(f'rate: expected > 0, got {rate}')
        with self.cond:
            self._reanchor_locked()
            self.rate = float(rate)

    def jump(self, bag_ns: int) -> None:
        """Set the bag time (a step while paused)."""
        with self.cond:
            self._reanchor_locked(bag_ns)


class Player:
    """Plays ``messages()`` (an iterable factory of (topic key, log time ns, payload)) through ``publish`` on a
    :class:`PlaybackClock`; handles loops, pause, resume and single steps."""

    def __init__(self, messages: Callable[[], Iterable[tuple[Any, int, Any]]], publish: Callable[[Any, int, Any], None],
                 clock: PlaybackClock, start_ns: int, end_ns: int, loop: bool = False, max_loops: int = 0,
                 topic_name: Callable[[Any], str] = str):
        self.messages = messages
        self.publish = publish
        self.clock = clock
        self.start_ns, self.end_ns = int(start_ns), int(end_ns)
        self.loop, self.max_loops = loop, max_loops
        self.topic_name = topic_name
        self.stats = PlayerStats()
        self._step_requests = 0
        self._step_results: list[bool] = []
        self.finished = False

    # -- requests (any thread) ---------------------------------------------------------------------------------
    def play_next(self, timeout: float = 5.0) -> bool:
        """While paused: publish the next message now (bag time jumps to it). False when not paused, at the end,
        or when the player does not take the step within `timeout`."""
        c = self.clock.cond
        with c:
            if not self.clock.paused or self.finished:
                return False
            self._step_requests += 1
            c.notify_all()
            end = time.monotonic() + timeout
            while not self._step_results and not self.finished:
                left = end - time.monotonic()
                if left <= 0:
                    self._step_requests = max(0, self._step_requests - 1)
                    return False
                c.wait(left)
            return self._step_results.pop(0) if self._step_results else False

    # -- the loop (one thread) -----------------------------------------------------------------------------------
    def _wait_due(self, t_ns: int, should_stop: Callable[[], bool]) -> Optional[str]:
        """Block until message time `t_ns` is due ('due'), a step is requested while paused ('step'), or stop."""
        c = self.clock.cond
        with c:
            while True:
                if should_stop():
                    return None
                if self.clock.paused:
                    if self._step_requests:
                        self._step_requests -= 1
                        return 'step'
                    c.wait(0.05)
                    continue
                left = self.clock.wall_of(t_ns) - time.monotonic()
                if left <= 0:
                    return 'due'
                c.wait(min(left, 0.05))

    def run(self, should_stop: Callable[[], bool] = lambda: False) -> PlayerStats:
        """Play (and loop) until the end or `should_stop()`."""
        try:
            while True:
                for key, t_ns, payload in self.messages():
                    how = self._wait_due(t_ns, should_stop)
                    if how is None:
                        return self.stats
                    if how == 'step':
                        self.clock.jump(t_ns)
                    target = self.clock.wall_of(t_ns)
                    self.publish(key, t_ns, payload)
                    s = self.stats
                    s.published += 1
                    name = self.topic_name(key)
                    s.per_topic[name] = s.per_topic.get(name, 0) + 1
                    if how == 'step':
                        s.stepped += 1
                        with self.clock.cond:
                            self._step_results.append(True)
                            self.clock.cond.notify_all()
                    else:
                        s.lateness.append(time.monotonic() - target)
                self.stats.loops += 1
                if not self.loop or (self.max_loops and self.stats.loops >= self.max_loops) or should_stop():
                    return self.stats
                self.clock.continue_at(self.start_ns, self.end_ns)
        finally:
            with self.clock.cond:
                self.finished = True
                self.clock.cond.notify_all()
