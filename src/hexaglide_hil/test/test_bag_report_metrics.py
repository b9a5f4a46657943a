"""Report metrics on synthetic series (no bag): the sea's own time from the sea clock or the first setpoint motion,
Welch spectrum of a known sine, sessions on one sea-time grid, RMS difference and residual lag; and report's
command-line errors (one line, no traceback) for bad paths."""
import math

import numpy as np
import pytest

from hexaglide_hil.recording import report
from hexaglide_hil.recording.report_metrics import (on_sea_grid, residual_lag, rms_difference, sea_time,
                                                    spectrum)
from hexaglide_hil.recording.session_data import Session


def _session(**kw):
    return Session(bag='x', t0_ns=0, duration=10.0, topics={}, **kw)


def test_bag_sea_time_from_clock_then_motion_then_bag_start():
    s = _session(sea_clock=[(3.0 + k, float(k)) for k in range(5)] + [(9.0, 5.0)])   # one outlier
    st = sea_time(s)
    assert st.offset == pytest.approx(3.0) and 'sea clock' in st.method
    t = np.arange(0, 10, 0.01)
    p = np.zeros((len(t), 6))
    p[t >= 2.5, 2] = 0.01 * (t[t >= 2.5] - 2.5)
    st = sea_time(_session(setpoint=(t, p)))
    assert st.offset == pytest.approx(2.52, abs=0.011) and 'first setpoint motion' in st.method
    assert sea_time(_session()).offset == 0.0


def test_bag_spectrum_finds_a_sine_and_its_power():
    dt, f0, amp = 0.004, 1.25, 0.002
    t = np.arange(0, 64, dt)
    y = np.stack([amp * np.sin(2 * math.pi * f0 * t), np.zeros_like(t)], -1)
    f, psd = spectrum(t, y)
    assert f[np.argmax(psd[:, 0])] == pytest.approx(f0, abs=f[1])
    power = np.sum(psd[:, 0]) * f[1]                  # Parseval: integral of the PSD = variance
    assert power == pytest.approx(amp ** 2 / 2, rel=0.05)
    assert np.all(psd[:, 1] == 0)


def test_bag_sessions_on_one_sea_grid_lag_and_difference():
    dt = 0.01
    t = np.arange(0, 20, dt)

    def sea(ts):
        return np.stack([np.sin(0.9 * ts) + 0.3 * np.sin(2.3 * ts), np.cos(0.5 * ts)], -1)
    a = (t, sea(t - 2.0))                 # sea starts at bag time 2.0
    b = (t, sea(t - 5.0) + 0.01)          # at 5.0, with an offset of 0.01
    c = (t, sea(t - 5.0 - 0.2))           # misaligned by 0.2 s
    al = on_sea_grid([a, b, c, None], [2.0, 5.0, 5.0, 0.0])
    assert al.t[0] == pytest.approx(-2.0) and al.t[-1] == pytest.approx(15.0 - dt, abs=1e-9)
    assert al.values[3] is None
    d = rms_difference(al)
    assert d[0] == [0.0, 0.0] and d[1] == pytest.approx([0.01, 0.01], abs=1e-6) and d[3] is None
    lag = residual_lag(al)
    assert lag[0] == 0.0 and abs(lag[1]) < dt / 2 and lag[2] == pytest.approx(0.2, abs=dt) and lag[3] is None


@pytest.mark.parametrize('args, why', [
    (['/no/such/bag'], 'no such bag'),
    (['{tmp}/file.txt'], 'not a bag'),
    (['{tmp}'], 'not a bag directory'),
    (['{tmp}/torn'], 'reindex'),
])
def test_bag_report_bad_paths_are_one_line_errors(tmp_path, capsys, args, why):
    (tmp_path / 'file.txt').write_text('x')
    (tmp_path / 'torn').mkdir()
    (tmp_path / 'torn' / 'torn_0.mcap').write_bytes(b'\x89MCAP0\r\n')
    rc = report.main([a.format(tmp=tmp_path) for a in args] + ['--out', str(tmp_path / 'out')])
    err = capsys.readouterr().err
    assert rc == 1 and why in err and len(err.strip().splitlines()) == 1 and 'Traceback' not in err
