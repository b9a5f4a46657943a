"""Multi-process: two sessions recorded by the installed recorder from the HIL-like publisher (session B rests 1 s
longer before its sea starts and its measured pose lags 4 cycles instead of 2), then the installed `report A B`:
campaign metadata shown, the sea-time alignment recovers the 1 s offset (same setpoint and balance wrench on the
sea's time), B's larger tracking error is in the differences table, and the HTML page renders in headless
Chromium (installed with apt-get when missing and allowed; otherwise the test says exactly why it skips)."""
import sys

import numpy as np
import pytest

from hexaglide_hil.recording import browser
from rosproc import params

pytestmark = pytest.mark.ros

RATE = 100.0


def _record(proc_manager, root, name, rest, delay, note):
    rec = proc_manager.start('hexaglide_hil', 'recorder', ros_args=params(
        bag_dir=str(root), session=name, diagnostics_period=0.0, note=f'"{note}"'))
    rec.wait_for_log('recording to', timeout=60)
    pub = proc_manager.start_cmd([sys.executable, '-m', 'hexaglide_hil.recording.bag_testsession', '--duration', '6',
                                  '--rate', str(RATE), '--rest', str(rest), '--delay-cycles', str(delay),
                                  '--wait-subscribers', '1', '--linger', '1.0'], name=f'pub_{name}')
    assert pub.wait(timeout=180) == 0, pub.log_tail()
    rec.stop()
    assert rec.clean_exit(), rec.log_tail()
    return root / name


@pytest.fixture(scope='module')
def compared(tmp_path_factory):
    """(report dir, metrics, sessions) of report A B, recorded once for the module."""
    from rosproc import ProcessManager, allocate_domain, release_domain, ros_env, use_domain
    root = tmp_path_factory.mktemp('compare')
    dom = allocate_domain()
    try:
        with use_domain(dom):
            mgr = ProcessManager(ros_env(dom), root / 'proc_logs')
            try:
                a = _record(mgr, root, 'run_a', rest=0.5, delay=2, note='controller A')
                b = _record(mgr, root, 'run_b', rest=1.5, delay=4, note='controller B, more lag')
                out = root / 'report'
                p = mgr.start('hexaglide_hil', 'report', args=[str(a), str(b), '--out', str(out), '--no-progress'])
                assert p.wait(timeout=300) == 0, p.log_tail()
            finally:
                mgr.stop_all()
    finally:
        release_domain(dom)
    from hexaglide_hil.recording.report import unique_labels
    from hexaglide_hil.recording.session_data import load_limits, load_session
    from hexaglide_hil.recording.report_compare import compare_metrics
    sessions = [load_session(a, False), load_session(b, False)]
    unique_labels(sessions)
    return out, compare_metrics(sessions, load_limits()), sessions


def test_report_compare_aligns_on_the_sea_time(compared):
    out, m, sessions = compared
    (off_a, how_a), (off_b, how_b) = m['sea_time']
    assert 'sea clock on /diagnostics' in how_a and 'sea clock on /diagnostics' in how_b
    # the sea starts `rest` s after the first cycle (the bag itself starts earlier, with the latched message)
    assert off_a - sessions[0].setpoint[0][0] == pytest.approx(0.5, abs=0.05)
    assert off_b - sessions[1].setpoint[0][0] == pytest.approx(1.5, abs=0.05)
    sp = m['setpoint']
    assert sp['overlap_s'] > 3.0
    assert max(sp['rms_diff'][1][:3]) < 2e-4                 # same sea: setpoints coincide (< 0.2 mm RMS)
    assert abs(sp['lag_s'][1]) <= 0.02                        # no residual lag after the alignment
    wr = m['wrench']
    assert wr['rms_diff'][1][0] < 0.05 and wr['rms_diff'][1][2] < 0.05      # N, balance wrench on the sea's time


def test_report_compare_shows_differences_and_campaign(compared):
    out, m, sessions = compared
    ta, tb = m['tracking']
    assert tb['rms']['x'] > 1.5 * ta['rms']['x']             # 4 cycles of lag against 2
    md = (out / 'summary.md').read_text()
    for section in ('## Campaign', '## Summary of differences', '## Tracking error per DoF',
                    '## Slider forces against the limit', '## Plots'):
        assert section in md
    assert '| note | controller A | controller B, more lag |' in md
    assert 'robot_config_hash' in md and 'git_revision' in md
    row = next(line for line in md.splitlines() if line.startswith('| tracking RMS e_x [mm] |'))
    cells = [c.strip() for c in row.strip('|').split('|')]
    assert float(cells[1]) == pytest.approx(ta['rms']['x'] * 1e3, abs=1e-3)
    assert float(cells[2]) == pytest.approx(tb['rms']['x'] * 1e3, abs=1e-3)
    assert cells[3].startswith('+')
    for png in ('compare_tracking.png', 'compare_spectra.png', 'compare_error_sea_time.png', 'compare_setpoint.png',
                'compare_wrench.png', 'compare_forces.png', 'compare_cycle_timing.png'):
        assert (out / png).read_bytes().startswith(b'\x89PNG') and (out / png).stat().st_size > 10_000, png
    for label in ('run_a', 'run_b'):
        assert (out / label / 'summary.md').is_file() and (out / label / 'index.html').is_file()
        assert f'({label}/index.html)' in md


def test_report_compare_html_renders_in_headless_chromium(compared):
    out, _, _ = compared
    chromium, why = browser.ensure_chromium(install=True)
    if chromium is None:
        pytest.skip(f'no headless browser: {why}')
    shot = out / 'screenshot.png'
    r = browser.render(out / 'index.html', chromium, screenshot=shot)
    assert r.render == 'ok', (r.render, r.images)
    loaded, total = map(int, r.images.split('/'))
    assert loaded == total == 7 and r.tables >= 4 and r.height > 2000
    assert 'Summary of differences' in r.dom
    from PIL import Image
    with Image.open(shot) as im:
        assert im.size[0] == 1280 and im.size[1] >= 2000
        px = np.asarray(im.convert('L'), dtype=float)
    assert px.std() > 10.0                                  # not a blank page
    sub = browser.render(out / 'run_b' / 'index.html', chromium)
    assert sub.render == 'ok' and sub.images == '6/6'
