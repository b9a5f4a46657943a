"""The single-session report: summary numbers, summary.md and the five plots of one bag."""
from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .report_metrics import sea_time
from .session_data import (DOF, ERR_DOF, EXPECTED, SLIDERS, STATE_ORDER, T_ERR, T_STATE, T_WRENCH, TIMING_STATUS,
                           TRACKING_STATUS, WRENCH_DOF, Limits, Session)

#: campaign keys shown first, in this order (then any other custom_data key)
CAMPAIGN_ROWS = ('note', 'session', 'started_utc', 'git_revision', 'robot_config', 'robot_config_hash',
                 'sea_state_seed', 'sea_state_origin', 'sea_state')


def summarize(s: Session, lim: Limits) -> dict[str, Any]:
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)    # all-NaN columns (slider absent) -> NaN
        return _summarize(s, lim)


def _summarize(s: Session, lim: Limits) -> dict[str, Any]:
    out: dict[str, Any] = {'duration_s': s.duration, 'missing': list(s.missing), 'wrong_type': list(s.wrong_type)}
    if s.error is not None:
        e = s.error[1]
        # judge tracking only while the controller was 'tracking' (controller/state, or the old header.frame_id)
        if s.error_source == T_ERR and 'tracking' in s.error_states:
            e = e[np.array([st == 'tracking' for st in s.error_states])]
            out['error_samples'] = f'{len(e)} samples while the controller was tracking'
        else:
            out['error_samples'] = f'{len(e)} samples'
        out['rms'] = dict(zip(ERR_DOF, np.sqrt(np.nanmean(e ** 2, axis=0)).tolist()))
        out['max'] = dict(zip(ERR_DOF, np.nanmax(np.abs(e), axis=0).tolist()))
    for name, j in (('state', s.state), ('feedforward', s.feedforward), ('command', s.command)):
        if j is None:
            continue
        with np.errstate(all='ignore'):
            out[f'{name}_peak_force'] = np.nanmax(np.abs(j.effort), axis=0).tolist() if np.isfinite(j.effort).any() else None
            out[f'{name}_peak_velocity'] = np.nanmax(np.abs(j.velocity), axis=0).tolist() if np.isfinite(j.velocity).any() else None
            out[f'{name}_position_range'] = ([np.nanmin(j.position, axis=0).tolist(), np.nanmax(j.position, axis=0).tolist()]
                                             if np.isfinite(j.position).any() else None)
    if s.state is not None and lim.lam_max is not None:
        with np.errstate(all='ignore'):
            use = np.maximum(np.nanmax(s.state.position, 0) / lim.lam_max, np.nanmin(s.state.position, 0) / lim.lam_min)
        out['stroke_usage'] = use.tolist()
    if s.state is not None and lim.v_max is not None and np.isfinite(s.state.velocity).any():
        out['velocity_usage'] = (np.nanmax(np.abs(s.state.velocity), 0) / lim.v_max).tolist()
    missed = _timing_counter(s, 'missed')
    out['missed_deadlines'] = missed
    out['cycles'] = _timing_counter(s, 'cycles')
    faults: dict[str, dict[str, Any]] = {}
    for t, name, msg in s.faults:
        f = faults.setdefault(name, {'status': name, 'message': msg, 'first_s': t, 'last_s': t, 'count': 0,
                                     'messages': set()})
        f['last_s'], f['count'] = t, f['count'] + 1
        f['messages'].add(msg)
    out['faults'] = [{**{k: v for k, v in f.items() if k != 'messages'}, 'distinct': len(f['messages'])}
                     for f in faults.values()]
    return out


def _num(v: str) -> Optional[float]:
    try:
        x = float(v)
        return x if math.isfinite(x) else None
    except (TypeError, ValueError):
        return None


def _timing_counter(s: Session, word: str) -> Optional[int]:
    """Last value of the first numeric timing key containing `word` (the controller's cumulative counter)."""
    last = None
    for _, kv in s.timing:
        for k, v in kv.items():
            if word in k.lower() and _num(v) is not None and not re.search(r'(rate|ratio|percent|frac)', k.lower()):
                last = _num(v)
                break
    return None if last is None else int(last)


def write_markdown(s: Session, summ: dict[str, Any], lim: Limits, out: Path, plots: list[str]) -> Path:
    L: list[str] = [f'# HIL session report: `{Path(s.bag).name}`', '',
                    f'- bag: `{s.bag}`, duration {s.duration:.1f} s, {sum(c for _, c in s.topics.values())} messages '
                    f'on {len(s.topics)} topics',
                    f'- setpoint from `{s.setpoint_source or "none"}`, tracking error '
                    f'{"from `" + s.error_source + "`" if s.error_source == T_ERR else (s.error_source or "not available")}'
                    + (f' (the measured TCP pose in `{s.error_frame}`: position error in the commanded TCP frame, '
                       f'rotation vector of R_cmd^T R_meas)' if s.error_frame else ''),
                    f'- limits: {lim.source}' + ('' if lim.f_max is not None else '; no force limit known '
                                                 '(pass --force-limit)'), '']
    L += ['## Campaign', ''] + campaign_table([s]) + ['']
    if s.missing or s.wrong_type:
        L += ['## Missing topics', '']
        L += [f'- `{t}` ({EXPECTED[t] if isinstance(EXPECTED[t], str) else " or ".join(EXPECTED[t])}) not in the bag' for t in s.missing]
        L += [f'- {w}' for w in s.wrong_type]
        L.append('')
    L += ['## Tracking error', '']
    if 'rms' in summ:
        L += [f'{summ["error_samples"]}, measured - setpoint', '', '| DoF | RMS | max |', '|---|---|---|']
        for k in ERR_DOF:
            f, unit = (1e3, 'mm') if k in ('x', 'y', 'z') else (180 / math.pi, 'deg')
            L.append(f'| {k} | {summ["rms"][k] * f:.3f} {unit} | {summ["max"][k] * f:.3f} {unit} |')
    else:
        L.append('not available (needs /hexaglide/tracking_error, or setpoint and measured pose)')
    L += ['', '## Sliders', '']
    if s.state is not None:
        pf = summ.get('state_peak_force')
        ff = summ.get('feedforward_peak_force')
        pv = summ.get('state_peak_velocity')
        rng = summ.get('state_position_range')
        L += ['| slider | min pos [m] | max pos [m] | stroke used | peak vel [m/s] | vel used | peak force [N] '
              '| peak feedforward [N] |', '|---|---|---|---|---|---|---|---|']
        for i, nm in enumerate(SLIDERS):
            def g(a: Any, k: int = i, fmt: str = '{:.3f}') -> str:
                return fmt.format(a[k]) if a is not None and a[k] is not None and math.isfinite(a[k]) else '-'
            L.append(f'| {nm} | {g(rng[0]) if rng else "-"} | {g(rng[1]) if rng else "-"} | '
                     f'{g(summ.get("stroke_usage"), fmt="{:.0%}")} | {g(pv)} | '
                     f'{g(summ.get("velocity_usage"), fmt="{:.0%}")} | {g(pf, fmt="{:.1f}")} | {g(ff, fmt="{:.1f}")} |')
    else:
        L.append(f'no slider state (`{T_STATE}`)')
    L += ['', '## Real-time loop', '']
    L.append(f'- cycles: {summ["cycles"] if summ["cycles"] is not None else "unknown"}; missed deadlines: '
             f'{summ["missed_deadlines"] if summ["missed_deadlines"] is not None else "unknown"} '
             f'(from `{s.timing_status or TIMING_STATUS}` on /diagnostics, {len(s.timing)} samples)')
    if s.timing:
        last = s.timing[-1][1]
        L.append('- last timing values: ' + ', '.join(f'{k}={v}' for k, v in last.items()))
    if s.controller_tracking:
        kv = s.controller_tracking
        L.append(f'- the controller\'s own tracking statistics (`{TRACKING_STATUS}`, last of the session, since its '
                 f'last statistics reset): ' + ', '.join(f'{k}={kv[k]}' for k in kv if k.startswith(('rms_', 'samples'))))
    L += ['', '## Balance wrench', '']
    if s.wrench is not None:
        st = sea_time(s)
        w = s.wrench[1]
        L += [f'{len(w)} samples in frame `{s.wrench_frame or "?"}`; sea time 0 at bag time {st.offset:.3f} s '
              f'({st.method})', '', '| component | mean | RMS about the mean | min | max |', '|---|---|---|---|---|']
        for k, name in enumerate(WRENCH_DOF):
            unit = 'N' if k < 3 else 'N m'
            col = w[:, k]
            L.append(f'| {name} [{unit}] | {np.mean(col):.3f} | {np.std(col):.3f} | {np.min(col):.3f} | '
                     f'{np.max(col):.3f} |')
    else:
        L.append(f'no balance wrench (`{T_WRENCH}`)')
    L += ['', '## Faults', '']
    if summ['faults']:
        L += ['| status | first message | first [s] | last [s] | reports | distinct messages |',
              '|---|---|---|---|---|---|']
        L += [f'| {f["status"]} | {f["message"][:200].replace("|", "/")} | {f["first_s"]:.2f} | {f["last_s"]:.2f} | '
              f'{f["count"]} | {f["distinct"]} |' for f in summ['faults']]
    else:
        L.append('none reported on /diagnostics')
    L += ['', '## Plots', ''] + [f'![{p}]({p})' for p in plots]
    L += ['', '## Topics', '', '| topic | type | messages |', '|---|---|---|']
    L += [f'| `{t}` | {ty} | {n} |' for t, (ty, n) in sorted(s.topics.items())]
    path = out / 'summary.md'
    path.write_text('\n'.join(L) + '\n', encoding='utf-8')
    return path


# ---------------------------------------------------------------------------------------------------------
# plots
# ---------------------------------------------------------------------------------------------------------

def _note(ax: Any, text: str) -> None:
    ax.text(0.5, 0.5, text, ha='center', va='center', transform=ax.transAxes, fontsize=9, color='0.4')


def _save(plt: Any, fig: Any, path: Path, files: list[str]) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    files.append(path.name)


def _per_dof(plt: Any, series: tuple[np.ndarray, np.ndarray] | None, scale: list[float], ylabels: list[str],
             missing: str, xlabel: str, figsize: tuple[float, float], lw: float) -> Any:
    """A 3 x 2 figure of (t, values (N, 6)), one axis per DoF (translations left, rotations right), or a note."""
    fig, axes = plt.subplots(3, 2, figsize=figsize, sharex=True)
    for k, ax in enumerate(axes.T.flat):
        if series is not None:
            ax.plot(series[0], series[1][:, k] * scale[k], lw=lw)
        else:
            _note(ax, missing)
        ax.set_ylabel(ylabels[k])
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    return fig


def make_plots(s: Session, lim: Limits, out: Path) -> list[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    files = []

    # pose: setpoint vs measured
    fig, axes = plt.subplots(3, 2, figsize=(12, 8), sharex=True)
    for k, ax in enumerate(axes.T.flat):
        f, unit = (1.0, 'm') if k < 3 else (180 / math.pi, 'deg')
        if s.setpoint is not None:
            v = s.setpoint[1][:, k]
            ax.plot(s.setpoint[0], (np.unwrap(v) if k >= 3 else v) * f, lw=1.0, label='setpoint')
        if s.pose is not None:
            v = s.pose[1][:, k]
            ax.plot(s.pose[0], (np.unwrap(v) if k >= 3 else v) * f, lw=0.8, ls='--', label='measured')
        if s.setpoint is None and s.pose is None:
            _note(ax, 'no pose topics')
        ax.set_ylabel(f'{DOF[k]} [{unit}]')
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc='upper right', fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel('t [s]')
    fig.suptitle('Platform pose: setpoint vs measured')
    _save(plt, fig, out / 'pose.png', files)

    # tracking error
    fig = _per_dof(plt, s.error, [1e3] * 3 + [180 / math.pi] * 3,
                   [f'e_{ERR_DOF[k]} [{"mm" if k < 3 else "deg"}]' for k in range(6)], 'no tracking error', 't [s]',
                   (12, 8), 0.8)
    fig.suptitle(f'Tracking error ({s.error_source or "n/a"})')
    _save(plt, fig, out / 'tracking_error.png', files)

    # sliders
    fig, axes = plt.subplots(3, 1, figsize=(12, 10), sharex=True)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    rows = [('position', 'λ [m]', lim.lam_min, lim.lam_max), ('velocity', 'λ̇ [m/s]', None, lim.v_max),
            ('effort', 'force [N]', None, lim.f_max)]
    for ax, (attr, label, lo, hi) in zip(axes, rows):
        drawn = False
        for i in range(6):
            c = colors[i % len(colors)]
            if s.state is not None and np.isfinite(getattr(s.state, attr)[:, i]).any():
                ax.plot(s.state.t, getattr(s.state, attr)[:, i], lw=0.8, color=c, label=SLIDERS[i])
                drawn = True
            if attr == 'position' and s.command is not None and np.isfinite(s.command.position[:, i]).any():
                ax.plot(s.command.t, s.command.position[:, i], lw=0.6, ls='--', color=c)
            if attr == 'effort' and s.feedforward is not None and np.isfinite(s.feedforward.effort[:, i]).any():
                ax.plot(s.feedforward.t, s.feedforward.effort[:, i], lw=0.6, ls=':', color=c)
                drawn = True
        if hi is not None:
            ax.axhline(float(np.min(hi)), color='r', lw=1.0, ls='-.', label='limit')
            ax.axhline(float(np.max(lo)) if lo is not None else -float(np.min(hi)), color='r', lw=1.0, ls='-.')
        if not drawn:
            _note(ax, f'no {attr} data')
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc='upper right', fontsize=7, ncol=7)
    axes[0].set_title('Sliders: measured (solid), command (dashed), feedforward (dotted), limits (red)')
    axes[-1].set_xlabel('t [s]')
    _save(plt, fig, out / 'sliders.png', files)

    # drive states
    fig, ax = plt.subplots(figsize=(12, 4))
    names = sorted({st for v in s.drive_states.values() for _, st in v},
                   key=lambda x: STATE_ORDER.index(x) if x in STATE_ORDER else 99)
    for i, nm in enumerate(SLIDERS):
        seq = s.drive_states.get(nm)
        if seq:
            ax.step([t for t, _ in seq], [names.index(st) + 0.06 * (i - 2.5) for _, st in seq], where='post',
                    lw=1.2, label=nm)
    if names:
        ax.set_yticks(range(len(names)), names, fontsize=8)
        ax.legend(loc='upper right', fontsize=7, ncol=6)
    else:
        _note(ax, 'no drive states on /diagnostics')
    ax.set_xlabel('t [s]')
    ax.set_title('CiA 402 drive states')
    ax.grid(alpha=0.3)
    _save(plt, fig, out / 'drive_states.png', files)

    # cycle timing
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4))
    src = s.state if s.state is not None else None
    if src is not None and len(src.t) > 2:
        dt = np.diff(src.t) * 1e3
        dt = dt[np.isfinite(dt)]
        a1.hist(dt, bins=80 if np.ptp(dt) > 1e-9 else 1, log=True)
        a1.set_xlabel(f'interval of {T_STATE} stamps [ms]')
        a1.set_ylabel('count')
        a1.set_title(f'p50 {np.percentile(dt, 50):.2f} ms, p99 {np.percentile(dt, 99):.2f} ms, max {dt.max():.2f} ms',
                     fontsize=9)
    else:
        _note(a1, 'no slider state stamps')
    plotted = False
    if s.timing:
        keys = [k for k in s.timing[-1][1] if _num(s.timing[-1][1][k]) is not None and
                re.search(r'(period|jitter|compute|latency|cycle_time)', k)]
        for k in keys[:8]:
            pts = [(t, _num(kv.get(k))) for t, kv in s.timing if _num(kv.get(k)) is not None]
            if pts:
                a2.plot([p[0] for p in pts], [p[1] for p in pts], lw=0.8, label=k)
                plotted = True
    if plotted:
        a2.legend(fontsize=7)
        a2.set_xlabel('t [s]')
        a2.set_title(f'{s.timing_status or TIMING_STATUS} (/diagnostics)', fontsize=9)
    else:
        _note(a2, f'no {TIMING_STATUS} values')
    a1.grid(alpha=0.3)
    a2.grid(alpha=0.3)
    _save(plt, fig, out / 'cycle_timing.png', files)

    # balance wrench on the sea's own time
    st = sea_time(s)
    fig = _per_dof(plt, None if s.wrench is None else (s.wrench[0] - st.offset, s.wrench[1]), [1.0] * 6,
                   [f'{WRENCH_DOF[k]} [{"N" if k < 3 else "N m"}]' for k in range(6)], 'no balance wrench',
                   'sea time [s]', (12, 7), 0.7)
    fig.suptitle(f'Balance wrench ({s.wrench_frame or "frame ?"}) on the sea\'s time: {st.method}', fontsize=10)
    _save(plt, fig, out / 'balance_wrench.png', files)
    return files




def _cell(text: str, limit: int = 160) -> str:
    text = str(text).replace('|', '/').replace('\n', ' ')
    return text if len(text) <= limit else text[:limit - 3] + '...'


SEA_SPEC_KEYS = ('source', 'preset', 'preset_file', 'scale', 'rao', 'duration', 'ramp_time')


def sea_spec_text(spec: dict[str, Any]) -> str:
    """The identifying part of a sea-state spec: its source, preset, scale, RAO, duration and the parameters of
    the source in use (e.g. jonswap.*), not the defaults of the sources it does not use."""
    src = spec.get('source')
    if not isinstance(src, str):
        return ', '.join(f'{k}={spec[k]}' for k in sorted(spec) if k != 'preset_content')
    keys = [k for k in SEA_SPEC_KEYS if k in spec and spec[k] not in ('', None)]
    keys += sorted(k for k in spec if k.startswith(src + '.'))
    return ', '.join(f'{k}={spec[k]}' for k in keys)


def campaign_value(s: Session, key: str) -> str:
    """A campaign value as shown in a table (the sea-state spec shortened, the hash to 16 hex digits)."""
    v = s.campaign.get(key, '')
    if key == 'sea_state' and v:
        try:
            v = sea_spec_text(json.loads(v))
        except (ValueError, TypeError, AttributeError):
            pass
    if key == 'robot_config_hash' and v.startswith('sha256:'):
        v = v[:23]
    return v


def campaign_table(sessions: list[Session]) -> list[str]:
    """Markdown table of the campaign metadata, one column per session."""
    keys = [k for k in CAMPAIGN_ROWS if any(k in s.campaign for s in sessions)]
    keys += sorted({k for s in sessions for k in s.campaign} - set(keys) - {'recorder', 'provenance'})
    if any(s.sea_description for s in sessions):
        keys.append('sea state (/diagnostics)')
    if not keys:
        return ['no campaign metadata in the bag (recorded before the recorder stored it)']
    rows = ['| | ' + ' | '.join(f'`{s.label}`' for s in sessions) + ' |', '|---' * (len(sessions) + 1) + '|']
    for k in keys:
        vals = [s.sea_description if k == 'sea state (/diagnostics)' else campaign_value(s, k) for s in sessions]
        limit = 400 if k.startswith('sea') else 160
        rows.append(f'| {k} | ' + ' | '.join(_cell(v, limit) if v else '-' for v in vals) + ' |')
    prov = [s.campaign.get('provenance') for s in sessions if s.campaign.get('provenance')]
    if prov:
        rows += [''] + [f'- provenance of `{s.label}`: {_cell(s.campaign["provenance"], 400)}'
                        for s in sessions if s.campaign.get('provenance')]
    return rows
