"""Keyboard control of `replay` when its stdin is a terminal (the keys of ``ros2 bag play``): SPACE pauses and
resumes, RIGHT ARROW plays the next message while paused, UP / DOWN ARROW change the rate by 10 %.

The terminal is put in cbreak mode (no echo, no line buffering; Ctrl-C still interrupts) and restored on
:meth:`KeyboardControl.stop`, also when the player ends with an exception.
"""
from __future__ import annotations

import os
import select
import threading
from typing import Callable, Optional

KEYS = {b' ': 'toggle_paused', b'\x1b[C': 'play_next', b'\x1b[A': 'faster', b'\x1b[B': 'slower'}
HELP = 'keys: SPACE pause/resume, RIGHT play next message (paused), UP/DOWN rate +/-10 %'


def decode(buf: bytes) -> tuple[list[str], bytes]:
    """Actions in `buf` and the unfinished rest (an escape sequence cut in two reads)."""
    actions: list[str] = []
    i = 0
    while i < len(buf):
        if buf[i:i + 1] == b'\x1b':
            seq = buf[i:i + 3]
            if len(seq) < 3 and b'\x1b['.startswith(seq):
                return actions, buf[i:]          # wait for the rest of the sequence
            if seq in KEYS:
                actions.append(KEYS[seq])
            i += 3 if seq.startswith(b'\x1b[') else 1
            continue
        ch = buf[i:i + 1]
        if ch in KEYS:
            actions.append(KEYS[ch])
        i += 1
    return actions, b''


class KeyboardControl:
    """Reads keys from terminal `fd` in a thread and calls ``on_action(name)`` for each."""

    def __init__(self, fd: int, on_action: Callable[[str], None]):
        self.fd = fd
        self.on_action = on_action
        self._saved: Optional[list] = None
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None

    @staticmethod
    def available(fd: int) -> bool:
        try:
            return os.isatty(fd)
        except OSError:
            return False

    def start(self) -> None:
        import termios
        import tty
        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        self._thread = threading.Thread(target=self._loop, name='replay-keyboard', daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        rest = b''
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self.fd], [], [], 0.1)
                if not ready:
                    continue
                data = os.read(self.fd, 64)
            except OSError:
                return
            if not data:
                return
            actions, rest = decode(rest + data)
            for a in actions:
                try:
                    self.on_action(a)
                except Exception as exc:  # noqa: BLE001 - a key must never kill the player
                    print(f'replay: key {a}: {exc}', flush=True)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(1.0)
        if self._saved is not None:
            import termios
            try:
                termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            except (OSError, termios.error):
                pass
            self._saved = None
