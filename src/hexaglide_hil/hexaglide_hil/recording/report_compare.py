"""The comparison report of sessions A B [C ...] side by side: campaign metadata, tracking error per DoF (RMS, max,
spectra), slider forces against the limits, cycle timing, the balance wrench and the setpoint aligned on the sea's
own time, and a table of differences against the first session (the reference)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .campaign import COMPARABILITY_KEYS
from .report_metrics import (cycle_intervals, force_stats, on_sea_grid, residual_lag, rms_difference, sea_time,
                             spectrum, judged_error, tracking_stats)
from .report_single import _timing_counter, campaign_table
from .session_data import DOF, ERR_DOF, SLIDERS, WRENCH_DOF, Limits, Session

MM, DEG = 1e3, 180 / math.pi


def _unit(k: int) -> tuple[float, str]:
    return (MM, 'mm') if k < 3 else (DEG, 'deg')


def compare_metrics(sessions: list[Session], lim: Limits) -> dict[str, Any]:
    """Everything the comparison shows, as numbers (the reference is sessions[0])."""
    st = [sea_time(s) for s in sessions]
    offsets = [x.offset for x in st]
    out: dict[str, Any] = {'labels': [s.label for s in sessions], 'sea_time': [(x.offset, x.method) for x in st],
                           'tracking': [tracking_stats(s) for s in sessions],
                           'forces': [force_stats(s, lim) for s in sessions], 'warnings': []}
    cyc = []
    for s in sessions:
        dt = cycle_intervals(s)
        c = {'cycles': _timing_counter(s, 'cycles'), 'missed': _timing_counter(s, 'missed')}
        if dt is not None and len(dt):
            c.update(p50=float(np.percentile(dt, 50)), p99=float(np.percentile(dt, 99)), max=float(dt.max()))
        cyc.append(c)
    out['cycles'] = cyc
    for name, series in (('wrench', [s.wrench for s in sessions]), ('setpoint', [s.setpoint for s in sessions]),
                         ('pose', [s.pose for s in sessions])):
        al = on_sea_grid(series, offsets)
        out[name] = None if al is None else {'overlap_s': float(al.t[-1] - al.t[0]), 'rms_diff': rms_difference(al),
                                             'lag_s': residual_lag(al)}
        if al is None:
            out['warnings'].append(f'{name}: no common sea-time span (missing in a session, or no overlap)')
    ref = sessions[0].campaign
    for s in sessions[1:]:
        for key in COMPARABILITY_KEYS:
            a, b = ref.get(key, ''), s.campaign.get(key, '')
            if a and b and a != b:
                out['warnings'].append(f'`{s.label}` differs from `{sessions[0].label}` in {key}: the sessions '
                                       'are not the same experiment')
            elif not (a and b):
                out['warnings'].append(f'{key} not recorded for `{sessions[0].label if not a else s.label}`: '
                                       'comparability not proven')
    return out


# ---------------------------------------------------------------------------------------------------------
# the table of differences
# ---------------------------------------------------------------------------------------------------------

def _fmt(v: Optional[float], fmt: str = '{:.3f}') -> str:
    return '-' if v is None or (isinstance(v, float) and not math.isfinite(v)) else fmt.format(v)


#: row names whose values are already differences to the reference (no Δ column, reference '-')
DIFF_ROW = 'to the reference'


def difference_rows(sessions: list[Session], m: dict[str, Any]) -> list[tuple[str, list[Optional[float]], str]]:
    """(metric, value per session, format) for the table of differences."""
    rows: list[tuple[str, list[Optional[float]], str]] = [('duration [s]', [s.duration for s in sessions], '{:.1f}')]
    tr = m['tracking']
    for stat in ('rms', 'max'):
        for k, dof in enumerate(ERR_DOF):
            f, unit = _unit(k)
            rows.append((f'tracking {stat.upper() if stat == "rms" else stat} e_{dof} [{unit}]',
                         [t[stat][dof] * f if t else None for t in tr], '{:.3f}'))
    fo = m['forces']
    rows.append(('peak slider force, max over sliders [N]', [max(f['peak']) if f else None for f in fo], '{:.1f}'))
    rows.append(('p99 slider force, max over sliders [N]', [max(f['p99']) if f else None for f in fo], '{:.1f}'))
    if any(f and 'usage' in f for f in fo):
        rows.append(('peak force / limit [%]', [max(f['usage']) * 100 if f and 'usage' in f else None for f in fo],
                     '{:.1f}'))
    cy = m['cycles']
    rows.append(('cycles', [c['cycles'] for c in cy], '{:.0f}'))
    rows.append(('missed deadlines', [c['missed'] for c in cy], '{:.0f}'))
    rows.append(('missed deadlines [%]', [100 * c['missed'] / c['cycles'] if c['missed'] is not None and c['cycles']
                                          else None for c in cy], '{:.2f}'))
    for key in _common_timing_keys(sessions):
        rows.append((f'controller timing {key} (last value)', [_last_timing(s, key) for s in sessions], '{:.1f}'))
    for q in ('p50', 'p99', 'max'):
        rows.append((f'slider-state stamp interval {q} [ms]', [c.get(q) for c in cy], '{:.2f}'))
    if m['setpoint']:
        d = m['setpoint']['rms_diff']
        rows.append(('setpoint RMS difference to the reference, position [mm]',
                     [math.sqrt(sum(x * x for x in v[:3]) / 3) * MM if v else None for v in d], '{:.4f}'))
        rows.append(('setpoint RMS difference to the reference, rotation [deg]',
                     [math.sqrt(sum(x * x for x in v[3:]) / 3) * DEG if v else None for v in d], '{:.4f}'))
        rows.append(('setpoint lag after sea-time alignment, to the reference [ms]',
                     [x * 1e3 if x is not None else None for x in m['setpoint']['lag_s']], '{:.1f}'))
    if m.get('pose'):
        d = m['pose']['rms_diff']
        rows.append(('measured platform pose RMS difference to the reference, position [mm]',
                     [math.sqrt(sum(x * x for x in v[:3]) / 3) * MM if v else None for v in d], '{:.4f}'))
        rows.append(('measured platform pose RMS difference to the reference, rotation [deg]',
                     [math.sqrt(sum(x * x for x in v[3:]) / 3) * DEG if v else None for v in d], '{:.4f}'))
    if m['wrench']:
        for k, name in enumerate(WRENCH_DOF):
            rows.append((f'balance wrench {name}: RMS difference to the reference [{"N" if k < 3 else "N m"}]',
                         [v[k] if v else None for v in m['wrench']['rms_diff']], '{:.4f}'))
    for k, name in enumerate(WRENCH_DOF):
        rows.append((f'balance wrench {name}: mean [{"N" if k < 3 else "N m"}]',
                     [float(np.mean(s.wrench[1][:, k])) if s.wrench is not None else None for s in sessions],
                     '{:.3f}'))
    rows.append(('fault reports on /diagnostics', [float(len(s.faults)) for s in sessions], '{:.0f}'))
    return rows


def _last_timing(s: Session, key: str) -> Optional[float]:
    for _, kv in reversed(s.timing):
        try:
            return float(kv[key])
        except (KeyError, ValueError):
            continue
    return None


def _common_timing_keys(sessions: list[Session]) -> list[str]:
    """Numeric period / jitter / compute keys of the controller timing status that every session reports."""
    import re
    keys = None
    for s in sessions:
        have = {k for _, kv in s.timing[-1:] for k in kv if re.search(r'(period|jitter|compute|latency)', k)}
        keys = have if keys is None else keys & have
    return sorted(k for k in (keys or set()) if all(_last_timing(s, k) is not None for s in sessions))


def difference_table(sessions: list[Session], m: dict[str, Any]) -> list[str]:
    labels = [s.label for s in sessions]
    head = '| metric | ' + ' | '.join(f'`{labels[0]}` (reference)' if i == 0 else f'`{x}` | Δ `{x}` − `{labels[0]}`'
                                       for i, x in enumerate(labels)) + ' |'
    lines = [head, '|---' * (1 + 1 + 2 * (len(labels) - 1)) + '|']
    for name, vals, fmt in difference_rows(sessions, m):
        if DIFF_ROW in name:
            cells = ['-']
            for v in vals[1:]:
                cells += [_fmt(v, fmt), '-']
            lines.append(f'| {name} | ' + ' | '.join(cells) + ' |')
            continue
        cells = [_fmt(vals[0], fmt)]
        for v in vals[1:]:
            ref = vals[0]
            delta = (v - ref) if v is not None and ref is not None else None
            rel = f' ({delta / abs(ref):+.0%})' if delta is not None and ref and abs(ref) > 1e-12 else ''
            cells += [_fmt(v, fmt), (_fmt(delta, '{:+' + fmt[2:]) + rel) if delta is not None else '-']
        lines.append(f'| {name} | ' + ' | '.join(cells) + ' |')
    return lines


# ---------------------------------------------------------------------------------------------------------
# Markdown and plots
# ---------------------------------------------------------------------------------------------------------

def write_compare_markdown(sessions: list[Session], m: dict[str, Any], lim: Limits, out: Path, plots: list[str],
                           subreports: list[str]) -> Path:
    L = [f'# HIL sessions compared: {", ".join(f"`{s.label}`" for s in sessions)}', '']
    for s, sub, (off, how) in zip(sessions, subreports, m['sea_time']):
        L.append(f'- `{s.label}`: `{s.bag}`, {s.duration:.1f} s; sea time 0 at bag time {off:.3f} s ({how}); '
                 f'[single-session report]({sub}/index.html)')
    L += [f'- limits: {lim.source}' + ('' if lim.f_max is not None else '; no force limit known (--force-limit)'),
          f'- reference for the differences: `{sessions[0].label}`', '']
    if m['warnings']:
        L += ['## Warnings', ''] + [f'- {w}' for w in m['warnings']] + ['']
    L += ['## Campaign', ''] + campaign_table(sessions)
    L += ['', '## Summary of differences', ''] + difference_table(sessions, m)
    L += ['', '## Tracking error per DoF', '',
          'RMS / max of measured − setpoint while the controller was tracking.', '',
          '| DoF | ' + ' | '.join(f'`{s.label}` RMS | `{s.label}` max' for s in sessions) + ' |',
          '|---' * (1 + 2 * len(sessions)) + '|']
    for k, dof in enumerate(ERR_DOF):
        f, unit = _unit(k)
        cells = []
        for t in m['tracking']:
            cells += [_fmt(t['rms'][dof] * f) if t else '-', _fmt(t['max'][dof] * f) if t else '-']
        L.append(f'| {dof} [{unit}] | ' + ' | '.join(cells) + ' |')
    L += ['', '## Slider forces against the limit', '',
          '| slider | ' + ' | '.join(f'`{s.label}` peak [N]' for s in sessions) + ' | limit [N] |',
          '|---' * (2 + len(sessions)) + '|']
    for i, nm in enumerate(SLIDERS):
        L.append(f'| {nm} | ' + ' | '.join(_fmt(f['peak'][i], '{:.1f}') if f else '-' for f in m['forces']) +
                 f' | {_fmt(float(lim.f_max[i]), "{:.0f}") if lim.f_max is not None else "-"} |')
    L += ['', '## Plots', ''] + [f'![{p}]({p})' for p in plots]
    path = out / 'summary.md'
    path.write_text('\n'.join(L) + '\n', encoding='utf-8')
    return path


def _decimate(t: np.ndarray, y: np.ndarray, n: int = 6000) -> tuple[np.ndarray, np.ndarray]:
    step = max(1, len(t) // n)
    return t[::step], y[::step]


def make_compare_plots(sessions: list[Session], m: dict[str, Any], lim: Limits, out: Path) -> list[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    files: list[str] = []
    labels = [s.label for s in sessions]
    offsets = [o for o, _ in m['sea_time']]
    x = np.arange(3)
    width = 0.8 / len(sessions)

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        files.append(name)

    # tracking RMS (bars) and max (markers) per DoF
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for j, (ax, dofs) in enumerate(zip(axes, (ERR_DOF[:3], ERR_DOF[3:]))):
        f, unit = _unit(3 * j)
        for i, t in enumerate(m['tracking']):
            if not t:
                continue
            pos = x + (i - (len(sessions) - 1) / 2) * width
            ax.bar(pos, [t['rms'][d] * f for d in dofs], width, label=f'{labels[i]} RMS')
            ax.plot(pos, [t['max'][d] * f for d in dofs], 'kv', ms=5, label='max' if i == 0 else None)
        ax.set_xticks(x, [f'e_{d}' for d in dofs])
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3, axis='y')
    axes[0].legend(fontsize=8)
    fig.suptitle('Tracking error per DoF: RMS (bars) and max (triangles)')
    save(fig, 'compare_tracking.png')

    # spectra of the tracking error
    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
    for i, s in enumerate(sessions):
        got = judged_error(s)
        sp = spectrum(*got) if got is not None and len(got[0]) > 16 else None
        for k, ax in enumerate(axes.T.flat):
            if sp is not None:
                f, unit = _unit(k)
                ax.semilogy(sp[0][1:], sp[1][1:, k] * f * f, lw=0.9, label=labels[i])
    for k, ax in enumerate(axes.T.flat):
        ax.set_ylabel(f'e_{ERR_DOF[k]} [{_unit(k)[1]}²/Hz]', fontsize=8)
        ax.grid(alpha=0.3, which='both')
    for ax in axes[-1]:
        ax.set_xlabel('frequency [Hz]')
    axes[0, 0].legend(fontsize=8)
    fig.suptitle('Tracking error power spectral density (Welch, Hann)')
    save(fig, 'compare_spectra.png')

    # tracking error, setpoint and balance wrench on the sea's own time
    for name, title, getter, names, unit_of in (
            ('compare_error_sea_time.png', 'Tracking error on the sea\'s time', lambda s: s.error,
             [f'e_{d}' for d in ERR_DOF], lambda k: _unit(k)),
            ('compare_setpoint.png', 'Setpoint on the sea\'s time (same sea: the curves coincide)',
             lambda s: s.setpoint, DOF, lambda k: (1.0, 'm') if k < 3 else (DEG, 'deg')),
            ('compare_wrench.png', 'Balance wrench on the sea\'s time', lambda s: s.wrench, WRENCH_DOF,
             lambda k: (1.0, 'N') if k < 3 else (1.0, 'N m'))):
        fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
        for i, s in enumerate(sessions):
            ser = getter(s)
            if ser is None:
                continue
            t, y = _decimate(ser[0] - offsets[i], ser[1])
            for k, ax in enumerate(axes.T.flat):
                ax.plot(t, y[:, k] * unit_of(k)[0], lw=0.7, label=labels[i])
        for k, ax in enumerate(axes.T.flat):
            ax.set_ylabel(f'{names[k]} [{unit_of(k)[1]}]')
            ax.grid(alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel('sea time [s]')
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(title)
        save(fig, name)

    # slider forces against the limit
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    xs = np.arange(6)
    w6 = 0.8 / len(sessions)
    for i, fo in enumerate(m['forces']):
        if not fo:
            continue
        pos = xs + (i - (len(sessions) - 1) / 2) * w6
        axes[0].bar(pos, fo['peak'], w6, label=labels[i])
        axes[1].bar(pos, fo['p99'], w6, label=labels[i])
    for ax, what in zip(axes, ('peak |force|', '99th percentile |force|')):
        if lim.f_max is not None:
            ax.axhline(float(np.min(lim.f_max)), color='r', ls='-.', lw=1, label='limit')
        ax.set_xticks(xs, SLIDERS, fontsize=8)
        ax.set_ylabel('N')
        ax.set_title(what, fontsize=10)
        ax.grid(alpha=0.3, axis='y')
    axes[0].legend(fontsize=8)
    fig.suptitle('Slider forces against the limit')
    save(fig, 'compare_forces.png')

    # cycle timing
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4))
    all_dt = [cycle_intervals(s) for s in sessions]
    finite = [d for d in all_dt if d is not None and len(d)]
    if finite:
        hi = max(float(np.percentile(d, 99.9)) for d in finite)
        bins = np.linspace(0, max(hi, 1e-3) * 1.05, 80)
        for i, d in enumerate(all_dt):
            if d is not None and len(d):
                a1.hist(np.clip(d, 0, bins[-1]), bins=bins, histtype='step', log=True, label=labels[i])
        a1.legend(fontsize=8)
    a1.set_xlabel('interval between slider-state stamps [ms]')
    a1.set_ylabel('count')
    miss = [100 * c['missed'] / c['cycles'] if c['missed'] is not None and c['cycles'] else 0.0 for c in m['cycles']]
    a2.bar(labels, miss, color=[f'C{i}' for i in range(len(labels))])
    a2.set_ylabel('missed deadlines [%]')
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    fig.suptitle('Cycle timing')
    save(fig, 'compare_cycle_timing.png')
    return files
