"""A headless Chromium for checking that a report's HTML page renders, and for its screenshot.

    python -m hexaglide_hil.recording.browser --install            # idempotent: finds or installs chromium
    python -m hexaglide_hil.recording.browser PAGE.html [--screenshot OUT.png] [--width 1280]

Chromium runs with ``--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
--disable-background-networking --disable-component-update --disable-sync``, a fresh ``--user-data-dir`` per run
and a virtual-time budget, on a ``file://`` URL only. :func:`ensure_chromium` finds ``$HEXAGLIDE_CHROMIUM``,
``chromium``, ``chromium-browser`` or ``google-chrome``; if none is there and we are root on a Debian/Ubuntu
machine it runs ``apt-get install -y chromium`` once (``apt-get update`` first only if the package is unknown),
under a lock so concurrent test runs do not collide; otherwise it says why there is none.
"""
from __future__ import annotations

import argparse
import fcntl
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

NAMES = ('chromium', 'chromium-browser', 'google-chrome', 'google-chrome-stable')
FLAGS = ('--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync',
         '--hide-scrollbars', '--disable-dev-shm-usage')
LOCK = Path(tempfile.gettempdir()) / 'hexaglide_chromium_install.lock'


def find_chromium() -> Optional[str]:
    env = os.environ.get('HEXAGLIDE_CHROMIUM')
    if env and Path(env).is_file() and os.access(env, os.X_OK):
        return env
    for name in NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def _apt_install(log: list[str]) -> bool:
    def run(cmd: list[str], timeout: float) -> subprocess.CompletedProcess:
        log.append('$ ' + ' '.join(cmd))
        res = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout,
                             env={**os.environ, 'DEBIAN_FRONTEND': 'noninteractive'})
        log.append('\n'.join(res.stdout.strip().splitlines()[-5:]))
        return res
    # (bounded so a test that installs stays inside pytest's 600 s timeout; ~1 min here for ~150 MB)
    res = run(['apt-get', 'install', '-y', 'chromium'], 400)
    if res.returncode != 0 and re.search(r'Unable to locate|has no installation candidate', res.stdout):
        run(['apt-get', 'update'], 120)
        res = run(['apt-get', 'install', '-y', 'chromium'], 400)
    return res.returncode == 0


def ensure_chromium(install: bool = True) -> tuple[Optional[str], str]:
    """(path of a chromium, '') or (None, why there is none)."""
    path = find_chromium()
    if path or not install:
        return path, '' if path else f'no chromium on PATH ({", ".join(NAMES)}) and installing was not allowed'
    if not shutil.which('apt-get'):
        return None, 'no chromium on PATH and no apt-get to install it (install chromium, or set $HEXAGLIDE_CHROMIUM)'
    if os.geteuid() != 0:
        return None, 'no chromium on PATH and not root: run `sudo apt-get install -y chromium` once'
    log: list[str] = []
    with open(LOCK, 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)          # one installer at a time; the next one finds it installed
        try:
            path = find_chromium()
            if path is None:
                try:
                    ok = _apt_install(log)
                except (OSError, subprocess.TimeoutExpired) as exc:
                    ok = False
                    log.append(f'{type(exc).__name__}: {exc}')
                path = find_chromium() if ok else None
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    if path is None:
        return None, 'apt-get install -y chromium failed: ' + ' | '.join(x for x in log if x)[-600:]
    return path, ''


@dataclass
class Rendered:
    """What the page reported after loading (report_html's check) and the screenshot, if one was taken."""

    render: str            # 'ok' | 'broken' | '' (the check did not run)
    images: str            # 'loaded/total'
    tables: int
    height: int
    dom: str
    screenshot: Optional[Path] = None


def _run(chromium: str, args: list[str], timeout: float) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix='hexaglide_chromium_') as profile:
        cmd = [chromium, *FLAGS, f'--user-data-dir={profile}', '--virtual-time-budget=10000', *args]
        return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=timeout,
                              env={**os.environ, 'HOME': profile})


def render(page: Path, chromium: str, screenshot: Optional[Path] = None, width: int = 1280,
           max_height: int = 16000, timeout: float = 120.0) -> Rendered:
    """Load `page` headless, read the page's own load check from the DOM, optionally take a full-page
    screenshot (height from the page, at most `max_height`)."""
    url = Path(page).resolve().as_uri()
    res = _run(chromium, ['--dump-dom', f'--window-size={width},1000', url], timeout)
    dom = res.stdout
    body = re.search(r'<body([^>]*)>', dom)
    attrs = dict(re.findall(r'data-([a-z]+)="([^"]*)"', body.group(1))) if body else {}
    out = Rendered(render=attrs.get('render', ''), images=attrs.get('images', ''),
                   tables=int(attrs.get('tables', '0') or 0), height=int(attrs.get('height', '0') or 0), dom=dom)
    if res.returncode != 0 and not dom:
        raise RuntimeError(f'chromium --dump-dom failed (rc {res.returncode}): {res.stderr.strip()[-400:]}')
    if screenshot is not None:
        h = min(max(out.height, 600), max_height)
        res = _run(chromium, [f'--screenshot={Path(screenshot).resolve()}', f'--window-size={width},{h}', url], timeout)
        if not Path(screenshot).is_file():
            raise RuntimeError(f'chromium --screenshot wrote nothing (rc {res.returncode}): '
                               f'{res.stderr.strip()[-400:]}')
        out.screenshot = Path(screenshot)
    return out


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m hexaglide_hil.recording.browser', description=__doc__.split('\n\n')[0])
    ap.add_argument('page', nargs='?', help='HTML page to load')
    ap.add_argument('--install', action='store_true', help='install chromium with apt-get if it is missing')
    ap.add_argument('--screenshot', help='write a full-page PNG here')
    ap.add_argument('--width', type=int, default=1280)
    args = ap.parse_args(argv)
    chromium, why = ensure_chromium(install=args.install)
    if chromium is None:
        print(f'browser: {why}', file=sys.stderr)
        return 1
    print(f'browser: {chromium}')
    if args.page:
        r = render(Path(args.page), chromium, Path(args.screenshot) if args.screenshot else None, args.width)
        print(f'browser: render {r.render or "?"}, images {r.images}, tables {r.tables}, height {r.height} px'
              + (f', screenshot {r.screenshot}' if r.screenshot else ''))
        return 0 if r.render == 'ok' else 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
