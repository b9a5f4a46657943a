"""`report`: plots, a Markdown summary and an HTML page of recorded HIL sessions, straight from the bags.

    report BAG [--out DIR] [--config hexaglide.yaml] [--force-limit N] [--progress/--no-progress]
    report A B [C ...] [--labels a,b,c] [--out DIR] ...

One bag: pose.png (setpoint vs measured, 6 DoF), tracking_error.png, sliders.png (position / velocity / force of the
six sliders against their limits, commands dashed), drive_states.png, cycle_timing.png, balance_wrench.png (on the
sea's own time), summary.md (campaign metadata, RMS / max tracking error per DoF, peak forces, limit usage, missed
deadlines, faults, balance wrench, topics found or missing) and index.html (the same, with the plots).

Several bags: the sessions side by side (report_compare.py) - campaign metadata, a summary table of differences
against the first bag, tracking error per DoF (RMS, max, spectra), slider forces against the limits, cycle timing,
setpoint and balance wrench aligned on the sea's own time - plus one single-session report per bag in DIR/<label>/.
Reads with rosbags only (no ROS needed), so it also runs on a laptop. Topics and fields read: docs/recording.md.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Optional

from .bagio import BagError
from .report_html import write_html
from .report_single import make_plots, summarize, write_markdown
from .session_data import Limits, Session, load_limits, load_session


def _default_out(bags: list[Path]) -> Path:
    names = [b.stem if b.is_file() else (b.parent.name if b.name == 'metadata.yaml' else b.name) for b in bags]
    return Path('out') / (f'{names[0]}_report' if len(names) == 1 else 'compare_' + '_vs_'.join(names))


def _single(s: Session, lim: Limits, out: Path) -> tuple[Path, dict[str, Any]]:
    out.mkdir(parents=True, exist_ok=True)
    summ = summarize(s, lim)
    plots = make_plots(s, lim, out)
    md = write_markdown(s, summ, lim, out, plots)
    write_html(md, f'HIL session report: {s.label}')
    return md, summ


def make_report(bag: str | Path, out: Optional[str | Path] = None, config: Optional[str] = None,
                force_limit: Optional[float] = None, progress: Optional[bool] = None) -> tuple[Path, dict[str, Any]]:
    """One session: load, summarize, plot, summary.md + index.html; returns (summary.md path, summary dict)."""
    bag = Path(bag)
    out = Path(out) if out else _default_out([bag])
    s = load_session(bag, progress)
    return _single(s, load_limits(config, force_limit), out)


def unique_labels(sessions: list[Session], labels: Optional[list[str]] = None) -> None:
    """Give every session a distinct label (given ones, else the bag names; duplicates get _2, _3 ...)."""
    if labels:
        if len(labels) != len(sessions):
            raise ValueError(f'--labels: {len(labels)} labels for {len(sessions)} bags')
        for s, lab in zip(sessions, labels):
            s.label = lab
    seen: dict[str, int] = {}
    for s in sessions:
        base = s.label or 'session'
        seen[base] = seen.get(base, 0) + 1
        if seen[base] > 1:
            s.label = f'{base}_{seen[base]}'


def make_comparison(bags: list[str | Path], out: Optional[str | Path] = None, config: Optional[str] = None,
                    force_limit: Optional[float] = None, progress: Optional[bool] = None,
                    labels: Optional[list[str]] = None) -> tuple[Path, dict[str, Any]]:
    """Sessions side by side (the first is the reference); returns (summary.md path, comparison metrics)."""
    from .report_compare import compare_metrics, make_compare_plots, write_compare_markdown
    paths = [Path(b) for b in bags]
    out = Path(out) if out else _default_out(paths)
    sessions = [load_session(b, progress) for b in paths]
    unique_labels(sessions, labels)
    lim = load_limits(config, force_limit)
    out.mkdir(parents=True, exist_ok=True)
    subs = []
    for s in sessions:
        _single(s, lim, out / s.label)
        subs.append(s.label)
    m = compare_metrics(sessions, lim)
    plots = make_compare_plots(sessions, m, lim, out)
    md = write_compare_markdown(sessions, m, lim, out, plots, subs)
    write_html(md, 'HIL sessions compared: ' + ', '.join(s.label for s in sessions))
    return md, m


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='report', description=__doc__.split('\n\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument('bags', nargs='+', metavar='BAG', help='bag directory, its metadata.yaml, or an .mcap file; '
                                                           'several bags: compared side by side (first = reference)')
    ap.add_argument('--out', help='output directory (default out/<bag>_report or out/compare_<A>_vs_<B>...)')
    ap.add_argument('--labels', help='comma-separated names of the sessions in a comparison (default: bag names)')
    ap.add_argument('--config', help='robot model YAML for the slider limits (default config/hexaglide.yaml)')
    ap.add_argument('--force-limit', type=float, help='slider force limit [N] drawn and reported')
    g = ap.add_mutually_exclusive_group()
    g.add_argument('--progress', dest='progress', action='store_true', default=None)
    g.add_argument('--no-progress', dest='progress', action='store_false')
    return ap


def main(argv: Optional[list[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if len(args.bags) == 1:
            if args.labels:
                raise ValueError('--labels needs two or more bags')
            md, summ = make_report(args.bags[0], args.out, args.config, args.force_limit, args.progress)
            missing = summ['missing']
        else:
            labels = [x.strip() for x in args.labels.split(',')] if args.labels else None
            md, _ = make_comparison(args.bags, args.out, args.config, args.force_limit, args.progress, labels)
            missing = []
    except (BagError, ValueError) as exc:
        print(f'report: {exc}', file=sys.stderr)
        return 1
    except OSError as exc:              # output directory not writable, ...
        print(f'report: {exc.filename or ""}: {exc.strerror or exc}', file=sys.stderr)
        return 1
    print(md.read_text())
    if missing:
        print(f'report: missing topics: {", ".join(missing)}', file=sys.stderr)
    print(f'report written to {md.parent} (open {md.with_name("index.html")})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
