"""Shared helper (no tests) of the drive-master tests, unit and multi-process: the master's cycle in a thread."""
from __future__ import annotations

import threading


def run_cycles(master, fn, n_cycles: int | None, daemon: bool = False):
    """Start ``master.run`` in a thread; ``fn(feedback, i)`` returns cycle i's command (or None to hold). The cycle
    stops itself after ``n_cycles`` (None: when the caller sets ``stop``). Returns (thread, stop event, feedback
    log), the log filled live, one CycleFeedback per cycle."""
    stop = threading.Event()
    log = []

    def cyc(fb):
        log.append(fb)
        if n_cycles is not None and len(log) >= n_cycles:
            stop.set()
        return fn(fb, len(log) - 1)
    th = threading.Thread(target=master.run, args=(cyc, stop), daemon=daemon)
    th.start()
    return th, stop, log
