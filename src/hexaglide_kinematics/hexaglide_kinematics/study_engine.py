"""Batch engine of the design study: motion-law cases -> compiled kernel in chunks -> per-case maxima -> per-law tables.

One *case* is one thesis simulation (one grid point, one orientation offset, one law, two periods). A chunk holds
whole cases; the kernel (kernels/study.py) runs every sample of a case through the core's per-pose kernels (full
inverse dynamics with reactions, limits) and keeps only the per-case maxima and the sample where each occurs
(memory ~ cases x chains, not poses). :func:`evaluate_poses` is the same evaluation through the public Robot API,
per pose; the tests hold the engine against it (and against a per-pose loop, :func:`run_case_loop`).

Periodicity: the imposed motion (eq. 4.1) is exactly periodic and every quantity here is an instantaneous function
of (pose, twist, accel) (inverse kinematics and rigid-body inverse dynamics have no state), so the samples of the
second and later periods repeat those of the first. By default only the N distinct phases of one period are
evaluated (``periodic_shortcut=True``); ``periodic_shortcut=False`` evaluates all periods x N samples literally
(the test suite checks both give identical maxima).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from .kernels import study as KS

from .study_laws import LAWS, LawCases, MotionLaw, StudySpec, law_cases, sample_times, trajectory

__all__ = ["ABS_QUANTITIES", "QUANTITY_INFO", "CaseReduction", "LawResult", "StudyResult", "run_study",
           "evaluate_poses", "pose_at", "run_case_loop", "geometry_mirror",
           "model_is_mirror_symmetric", "mirror_case_index", "MIRROR_CHAINS", "MIRROR_SIGN", "MIRROR_PAIRS"]

# quantities whose max |.| over time is the requirement (thesis eq. 4.3-4.6, Fig. 4-14)
ABS_QUANTITIES: tuple[str, ...] = ("lamd", "lamdd", "tau", "F_Ay", "F_Az", "T_Ax", "T_Ay", "T_Az", "U_force",
                                   "UB_force")
QUANTITY_INFO: dict[str, tuple[str, str, str]] = {
    # key: (label, unit, thesis reference)
    "stroke": ("max stroke max(lambda)-min(lambda)", "m", "eq. 4.2"),
    "lamd": ("max |lambda_dot|", "m/s", "eq. 4.3"),
    "lamdd": ("max |lambda_ddot|", "m/s^2", "eq. 4.3"),
    "tau": ("max |tau| (actuating force)", "N", "eq. 4.4"),
    "F_Ay": ("max |F_Ay| (slider reaction y)", "N", "eq. 4.5"),
    "F_Az": ("max |F_Az| (slider reaction z)", "N", "eq. 4.5"),
    "T_Ax": ("max |T_Ax| (slider reaction torque x)", "N m", "eq. 4.6"),
    "T_Ay": ("max |T_Ay| (slider reaction torque y)", "N m", "eq. 4.6"),
    "T_Az": ("max |T_Az| (slider reaction torque z)", "N m", "eq. 4.6"),
    "U_force": ("max U-joint force magnitude |UA| (slider joint)", "N", "Fig. 4-14, App. C"),
    "UB_force": ("max platform-joint force magnitude |UB|", "N", "App. C"),
    "combined": ("max combined carriage load fv (actuator catalogue)", "-", "catalogue"),
}
# loads of the combined carriage load fv = sum w_k |load_k| (study_actuator.combined_weights), kernel order
COMBINED_LOADS: tuple[str, ...] = ("F_Ay", "F_Az", "T_Ax", "T_Ay", "T_Az")
MARGIN_NAMES: tuple[str, ...] = ("reach", "stroke_low", "stroke_high", "ujoint", "platform_joint", "leg_clearance",
                                 "conditioning")      # limits.MARGINS order (the kernel's worst-margin columns)
STATUS_OK, STATUS_LIMIT, STATUS_UNREACHABLE = 0, 1, 2
STATUS_NAMES = {STATUS_OK: "ok", STATUS_LIMIT: "limit violated", STATUS_UNREACHABLE: "unreachable"}


def geometry_mirror(n_t: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Samples of one period whose POSE repeats: sin(2 pi k/N) = sin(2 pi (N/2 - k)/N).

    Returns (subset, gather): evaluate pose-only quantities at ``subset`` (the samples with cos >= 0) and expand
    with ``values_subset[gather]`` to all N samples. None when N is odd (no integer mirror sample).
    """
    if n_t % 2:
        return None
    k = np.arange(n_t)
    c = np.cos(2.0 * np.pi * k / n_t)
    keep = c >= -1e-12
    mirror = np.where(keep, k, (n_t // 2 - k) % n_t)
    subset = np.nonzero(keep)[0]
    pos = np.full(n_t, -1)
    pos[subset] = np.arange(subset.size)
    gather = pos[mirror]
    assert np.all(gather >= 0)
    return subset, gather


def evaluate_poses(robot, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                   combined_weights: np.ndarray | None = None,
                   geometry: tuple[np.ndarray, np.ndarray] | None = None, n_cases: int | None = None
                   ) -> dict[str, np.ndarray]:
    """Every study quantity at every pose (M, 6) of the full rigid-body model, through the public core API only
    (ik_velocity, ik_acceleration, inverse_dynamics_detail, limit_margins), one call each per batch.

    ``geometry`` = (subset, gather) of :func:`geometry_mirror` evaluates the pose-only limit margins once per
    distinct pose of a case-major (n_cases, N) batch. Passive-joint angles and leg distances are read off the
    core's margins (angle = limit - margin, distance = margin + min distance, lambda = stroke_low margin +
    lam_min + slider_margin); the test suite checks this against robot.passive_joint_angles,
    robot.leg_distances and robot.ik.

    Returns lam, lamd, lamdd, tau, F_Ay, F_Az, T_Ax, T_Ay, T_Az, U_force, UB_force (M, 6); ujoint_angle, platform_angle
    (M, 6) [rad]; leg_distance (M, 15) [m]; margins {name: (M, ...)} (>= 0 inside the limits); combined (M, 6).
    """
    pose = np.asarray(pose, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        lamd = np.asarray(robot.ik_velocity(pose, twist))
        lamdd = np.asarray(robot.ik_acceleration(pose, twist, accel))
        det = robot.inverse_dynamics_detail(pose, twist, accel)
        if geometry is not None and n_cases:
            subset, gather = geometry
            n_t = gather.size
            sub_pose = pose.reshape(n_cases, n_t, 6)[:, subset].reshape(-1, 6)
            marg = robot.limit_margins(sub_pose)

            def expand(a):
                a = np.asarray(a)
                a = a.reshape((n_cases, subset.size) + a.shape[1:])[:, gather]
                return a.reshape((n_cases * n_t,) + a.shape[2:])
            margins = {k: expand(v) for k, v in marg.items()}
        else:
            margins = {k: np.asarray(v) for k, v in robot.limit_margins(pose).items()}
    # lambda (pose-only) from the stroke margin: stroke_low = lambda - (lam_min + slider_margin); NaN = no reach
    lam = margins["stroke_low"] + (robot.lam_min + robot.slider_margin)
    uj = robot.ujoint_max_angle - margins["ujoint"]
    pj = robot.platform_joint_max_angle - margins["platform_joint"]
    dist = margins["leg_clearance"] + robot.min_leg_distance
    rf = np.asarray(det.rail_force)
    rt = np.asarray(det.rail_torque)
    out = {
        "lam": lam, "lamd": lamd, "lamdd": lamdd, "tau": np.asarray(det.tau),
        "F_Ay": rf[..., 0], "F_Az": rf[..., 1],
        "T_Ax": rt[..., 0], "T_Ay": rt[..., 1], "T_Az": rt[..., 2],
        "U_force": np.asarray(det.ujoint_force_norm), "UB_force": np.asarray(det.platform_joint_force_norm),
        "ujoint_angle": uj, "platform_angle": pj, "leg_distance": dist,
        "margins": margins,
    }
    if combined_weights is not None:
        out["combined"] = sum(w * np.abs(out[k]) for w, k in zip(combined_weights, COMBINED_LOADS))
    return out


@dataclass
class CaseReduction:
    """Per-case extrema (C, ...) and the sample index (into the time vector) where each occurs."""

    absmax: dict[str, np.ndarray]
    absarg: dict[str, np.ndarray]
    lam_min: np.ndarray
    lam_max: np.ndarray
    lam_argmin: np.ndarray
    lam_argmax: np.ndarray
    ang_min: dict[str, np.ndarray]
    ang_max: dict[str, np.ndarray]
    ang_argmax: dict[str, np.ndarray]
    dist_min: np.ndarray          # (C, 15)
    dist_arg: np.ndarray
    status: np.ndarray            # (C,) STATUS_*
    worst_margin: dict[str, np.ndarray]   # name -> (C,) min margin over time and components
    worst_arg: dict[str, np.ndarray]

    @staticmethod
    def concat(parts: Sequence["CaseReduction"]) -> "CaseReduction":
        def cat_d(name):
            keys = getattr(parts[0], name).keys()
            return {k: np.concatenate([getattr(p, name)[k] for p in parts]) for k in keys}

        def cat(name):
            return np.concatenate([getattr(p, name) for p in parts])

        return CaseReduction(cat_d("absmax"), cat_d("absarg"), cat("lam_min"), cat("lam_max"), cat("lam_argmin"),
                             cat("lam_argmax"), cat_d("ang_min"), cat_d("ang_max"), cat_d("ang_argmax"),
                             cat("dist_min"), cat("dist_arg"), cat("status"), cat_d("worst_margin"),
                             cat_d("worst_arg"))


def reduce_cases(robot, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                 geometry: tuple[np.ndarray, np.ndarray] | None = None,
                 combined_weights: np.ndarray | None = None) -> CaseReduction:
    """Per-case extrema over time of every study quantity for (C, T, 6) poses, twists, accelerations (the
    compiled kernel kernels/study.py; ``geometry`` as in :func:`evaluate_poses`)."""
    C, T = pose.shape[:2]
    subset, gather = geometry if geometry is not None else (np.arange(T), np.arange(T))
    w = np.zeros(5) if combined_weights is None else np.asarray(combined_weights, dtype=float)
    f, i = np.float64, np.int64
    qmax, qarg = np.empty((C, KS.NQ, 6), f), np.empty((C, KS.NQ, 6), i)
    lmin, lmax, lmin_arg, lmax_arg = np.empty((C, 6), f), np.empty((C, 6), f), np.empty((C, 6), i), np.empty((C, 6), i)
    amin, amax, aarg = np.empty((C, 2, 6), f), np.empty((C, 2, 6), f), np.empty((C, 2, 6), i)
    dmin, darg, reach = np.empty((C, 15), f), np.empty((C, 15), i), np.empty(C, np.bool_)
    wmin, warg = np.empty((C, 7), f), np.empty((C, 7), i)
    KS.reduce_cases(robot.chain_table, robot.const_table, np.ascontiguousarray(pose), np.ascontiguousarray(twist),
                    np.ascontiguousarray(accel), np.ascontiguousarray(subset, dtype=i),
                    np.ascontiguousarray(gather, dtype=i), w, float(robot.slider_margin), robot.data.ws,
                    qmax, qarg, lmin, lmax, lmin_arg, lmax_arg, amin, amax, aarg, dmin, darg, reach, wmin, warg)
    keys = list(ABS_QUANTITIES) + (["combined"] if combined_weights is not None else [])
    absmax = {k: qmax[:, j] for j, k in enumerate(keys)}
    absarg = {k: qarg[:, j] for j, k in enumerate(keys)}
    angles = ("ujoint_angle", "platform_angle")
    worst = {k: wmin[:, j] for j, k in enumerate(MARGIN_NAMES)}
    violated = np.any(wmin < 0.0, axis=1)                 # a NaN worst margin is no evidence of a violation
    status = np.where(~reach, STATUS_UNREACHABLE, np.where(violated, STATUS_LIMIT, STATUS_OK)).astype(np.int8)
    return CaseReduction(absmax, absarg, lmin, lmax, lmin_arg, lmax_arg, {k: amin[:, j] for j, k in enumerate(angles)},
                         {k: amax[:, j] for j, k in enumerate(angles)}, {k: aarg[:, j] for j, k in enumerate(angles)},
                         dmin, darg, status, worst, {k: warg[:, j] for j, k in enumerate(MARGIN_NAMES)})


@dataclass
class LawResult:
    law: MotionLaw
    cases: LawCases
    t: np.ndarray                 # (T,) reported sample times [s]
    red: CaseReduction
    frequency: float
    elapsed: float = 0.0
    n_evaluated_poses: int = 0

    def usable(self, exclude_limit_violations: bool) -> np.ndarray:
        st = self.red.status
        return (st == STATUS_OK) if exclude_limit_violations else (st != STATUS_UNREACHABLE)

    def pose_at(self, case: int, k: int) -> np.ndarray:
        return pose_at(self.law, self.cases.offsets[case], self.cases.amplitude, self.frequency, self.t[k])


def pose_at(law: MotionLaw, offset: np.ndarray, amplitude: float, frequency: float, t: float) -> np.ndarray:
    """The platform pose of a case at time t (eq. 4.1; the pose part of study_laws.trajectory)."""
    pose = np.array(offset, dtype=float)
    pose[law.axis] += amplitude * np.sin(2.0 * np.pi * frequency * np.asarray(t, dtype=float))
    return pose


@dataclass
class StudyResult:
    spec: StudySpec
    laws: list[LawResult]
    robot_info: dict
    elapsed: float
    periodic_shortcut: bool
    exclude_limit_violations: bool
    margin_names: list[str] = field(default_factory=list)
    symmetry_used: bool = False

    @property
    def n_cases(self) -> int:
        return sum(lr.cases.n for lr in self.laws)


def _chunks(n_cases: int, n_t: int, chunk_poses: int) -> Iterable[tuple[int, int]]:
    per = max(1, chunk_poses // max(1, n_t))
    for s in range(0, n_cases, per):
        yield s, min(n_cases, s + per)


def _period_samples(t_eval: np.ndarray, frequency: float) -> int:
    """N when t_eval is exactly one period sampled at k/(N f), else -1."""
    n = t_eval.shape[0]
    if n >= 2 and abs(t_eval[1] - 1.0 / (n * frequency)) < 1e-12 / frequency and t_eval[0] == 0.0:
        return n
    return -1


def _run_chunk(args):
    robot, law, offsets, amplitude, frequency, t_eval, combined_weights = args
    pose, twist, accel = trajectory(law, offsets, amplitude, frequency, t_eval)
    n_t = t_eval.shape[0]
    geometry = geometry_mirror(n_t) if n_t == _period_samples(t_eval, frequency) else None
    return reduce_cases(robot, pose, twist, accel, geometry, combined_weights)


MIRROR_CHAINS = np.array([5, 4, 3, 2, 1, 0])            # chain i <-> 7 - i under y -> -y
MIRROR_SIGN = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # pose/twist/accel under y -> -y (omega: pseudo-vector)
_PAIRS = [(i, j) for i in range(6) for j in range(i + 1, 6)]
MIRROR_PAIRS = np.array([_PAIRS.index(tuple(sorted((5 - i, 5 - j)))) for i, j in _PAIRS])


def model_is_mirror_symmetric(robot, tol: float = 1e-9, n: int = 48, seed: int = 7) -> bool:
    """Numerical probe: does the core give chain-mirrored results for xz-plane-mirrored states?

    Chains 1<->6, 2<->5, 3<->4 under y -> -y, alpha -> -alpha, gamma -> -gamma (thesis 2.2.1 symmetry type 1).
    Random states near home are evaluated by the study's own kernel (as n one-sample cases); every study quantity
    (absolute values) must agree to ``tol`` relative. A model edited to be asymmetric fails the probe and the study
    then evaluates every case.
    """
    rng = np.random.default_rng(seed)
    home = np.asarray(robot.home_pose, dtype=float)
    pose = home + np.column_stack([rng.uniform(-0.3, 0.3, (n, 3)) * [1, 1, 0.6], rng.uniform(-0.2, 0.2, (n, 3))])
    twist = rng.normal(0.0, 0.5, (n, 6))
    accel = rng.normal(0.0, 3.0, (n, 6))
    a = reduce_cases(robot, pose[:, None], twist[:, None], accel[:, None])
    b = reduce_cases(robot, (pose * MIRROR_SIGN)[:, None], (twist * MIRROR_SIGN)[:, None],
                     (accel * MIRROR_SIGN)[:, None])
    pairs = [(a.absmax[k], b.absmax[k][:, MIRROR_CHAINS]) for k in a.absmax]
    pairs += [(np.abs(a.lam_min), np.abs(b.lam_min[:, MIRROR_CHAINS])), (a.dist_min, b.dist_min[:, MIRROR_PAIRS])]
    pairs += [(a.ang_max[k], b.ang_max[k][:, MIRROR_CHAINS]) for k in a.ang_max]
    for x, y in pairs:
        ok = np.isfinite(x) | np.isfinite(y)
        if not np.allclose(x[ok], y[ok], rtol=tol, atol=tol * (1.0 + np.nanmax(x[ok], initial=0.0))):
            return False
    for name in a.worst_margin:
        x, y = a.worst_margin[name], b.worst_margin[name]
        fin = np.isfinite(x) & np.isfinite(y)
        if not np.allclose(x[fin], y[fin], rtol=tol, atol=tol) or np.any(np.isfinite(x) != np.isfinite(y)):
            return False
    return True


def mirror_case_index(lc: LawCases) -> np.ndarray | None:
    """Index of the mirrored case (y0 -> -y0, alpha0 -> -alpha0, gamma0 -> -gamma0) of every case, or None when
    the case set is not closed under the mirror (asymmetric grid or offset set)."""
    def keys(a: np.ndarray) -> list[bytes]:
        r = np.ascontiguousarray(np.round(a, 10) + 0.0)    # + 0.0: -0.0 and 0.0 are one key
        return [row.tobytes() for row in r]
    where = {k: i for i, k in enumerate(keys(lc.offsets))}
    idx = np.array([where.get(k, -1) for k in keys(lc.offsets * MIRROR_SIGN)], dtype=np.int64)
    return None if np.any(idx < 0) else idx


def _mirror_reduction(sub: CaseReduction, src: np.ndarray, flip: np.ndarray, shift: int, n_t: int) -> CaseReduction:
    """Full per-case reduction from the computed half: mirrored cases take the chain-permuted values of their
    mirror, their time indices shifted by ``shift`` samples (half a period when the moving coordinate flips)."""
    def chains(a):
        out = a[src].copy()
        out[flip] = out[flip][:, MIRROR_CHAINS]
        return out

    def chains_t(a):
        out = chains(a)
        out[flip] = (out[flip] + shift) % n_t
        return out

    def pairs(a, t=False):
        out = a[src].copy()
        out[flip] = out[flip][:, MIRROR_PAIRS]
        if t:
            out[flip] = (out[flip] + shift) % n_t
        return out

    def scalar(a, t=False):
        out = a[src].copy()
        if t:
            out[flip] = (out[flip] + shift) % n_t
        return out

    return CaseReduction(
        {k: chains(v) for k, v in sub.absmax.items()}, {k: chains_t(v) for k, v in sub.absarg.items()},
        chains(sub.lam_min), chains(sub.lam_max), chains_t(sub.lam_argmin), chains_t(sub.lam_argmax),
        {k: chains(v) for k, v in sub.ang_min.items()}, {k: chains(v) for k, v in sub.ang_max.items()},
        {k: chains_t(v) for k, v in sub.ang_argmax.items()},
        pairs(sub.dist_min), pairs(sub.dist_arg, True), scalar(sub.status),
        {k: scalar(v) for k, v in sub.worst_margin.items()}, {k: scalar(v, True) for k, v in sub.worst_arg.items()})


def run_study(robot, spec: StudySpec, laws: Sequence[MotionLaw] = LAWS, *, chunk_poses: int = 100000,
              periodic_shortcut: bool = True, exclude_limit_violations: bool = False,
              combined_weights: np.ndarray | None = None, progress: bool = False,
              jobs: int = 1, symmetry: str = "auto") -> StudyResult:
    """Run the study of ``laws`` on ``robot`` (any object with the physics-core API of docs/CONTRACTS.md).

    symmetry: "auto" evaluates only one case of every mirror pair (y0 -> -y0, alpha0 -> -alpha0,
    gamma0 -> -gamma0) when :func:`model_is_mirror_symmetric` confirms the model is xz-symmetric, the grid and the
    offset set are mirror-closed and the periodic shortcut is on (N even); the mirror case's maxima are the
    chain-permuted values (1<->6, 2<->5, 3<->4) at the instant shifted by half a period when the moving coordinate
    changes sign (y, alpha, gamma). "off" evaluates every case.
    """
    if symmetry not in ("auto", "off"):
        raise ValueError(f"symmetry: expected 'auto' or 'off', got {symmetry!r}")
    t0 = time.perf_counter()
    t_all = sample_times(spec)
    n_per = spec.samples_per_period
    t_eval = t_all[:n_per] if periodic_shortcut else t_all
    n_t = t_eval.shape[0]
    all_cases = [(law, law_cases(law, spec)) for law in laws]
    use_sym = (symmetry == "auto" and periodic_shortcut and n_t % 2 == 0 and all_cases
               and model_is_mirror_symmetric(robot))
    plans = []
    for law, lc in all_cases:
        mirror = mirror_case_index(lc) if use_sym else None
        if mirror is not None:
            canon = np.nonzero(mirror >= np.arange(lc.n))[0]
        else:
            canon = np.arange(lc.n)
        plans.append((law, lc, mirror, canon))
    total = sum(len(canon) for *_, canon in plans)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="case", desc="evaluating cases", dynamic_ncols=True)
    tasks = []
    for law, lc, mirror, canon in plans:
        offs = lc.offsets[canon]
        for s, e in _chunks(len(canon), n_t, chunk_poses):
            tasks.append((law, offs[s:e], lc.amplitude))
    parts: dict[int, list] = {law.number: [] for law, _ in all_cases}

    def args_of(task):
        law, offs, amp = task
        return (robot, law, offs, amp, spec.frequency, t_eval, combined_weights)

    if jobs > 1 and len(tasks) > 1:
        from concurrent.futures import ProcessPoolExecutor
        import multiprocessing as mp
        with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("fork")) as ex:
            futs = [ex.submit(_run_chunk, args_of(t)) for t in tasks]
            for task, f in zip(tasks, futs):
                parts[task[0].number].append(f.result())
                if bar is not None:
                    bar.update(task[1].shape[0])
    else:
        for task in tasks:
            parts[task[0].number].append(_run_chunk(args_of(task)))
            if bar is not None:
                bar.update(task[1].shape[0])
    if bar is not None:
        bar.close()
    results = []
    for law, lc, mirror, canon in plans:
        red = CaseReduction.concat(parts[law.number])
        if mirror is not None:
            pos = np.full(lc.n, -1)
            pos[canon] = np.arange(len(canon))
            is_canon = pos >= 0
            src = np.where(is_canon, pos, pos[mirror])
            shift = 0 if MIRROR_SIGN[law.axis] > 0 else n_t // 2
            red = _mirror_reduction(red, src, ~is_canon, shift, n_t)
        results.append(LawResult(law, lc, t_all, red, spec.frequency, n_evaluated_poses=len(canon) * n_t))
    margin_names = list(results[0].red.worst_margin.keys()) if results else []
    info = {
        "name": robot.name, "source": robot.source, "mass_set": robot.mass_set,
        "payload_mass": float(robot.payload.mass),
        "home_pose": [float(v) for v in np.asarray(robot.home_pose)],
    }
    return StudyResult(spec, results, info, time.perf_counter() - t0, periodic_shortcut, exclude_limit_violations,
                       margin_names, symmetry_used=bool(use_sym))


def run_case_loop(robot, law: MotionLaw, offset: np.ndarray, amplitude: float, frequency: float,
                  t: np.ndarray) -> dict[str, np.ndarray]:
    """Reference: ONE case, a straightforward per-pose Python loop over the core's single-pose calls.

    Independent of the batch path (no chunking, no mirror, no margin arithmetic): robot.ik, ik_velocity,
    ik_acceleration, inverse_dynamics_detail, passive_joint_angles, leg_distances and check per pose.
    Returns the per-chain maxima of the same quantities (absmax per key, lam_min, lam_max, angle maxima, minimum
    leg distance per pair, ok flag). Used by the tests and by the benchmark's speed-up figure.
    """
    acc = {k: np.full(6, -np.inf) for k in ABS_QUANTITIES}
    lam_min, lam_max = np.full(6, np.inf), np.full(6, -np.inf)
    uj_max, pj_max = np.full(6, -np.inf), np.full(6, -np.inf)
    dmin = np.full(15, np.inf)
    ok = True
    reach = True
    for tk in t:
        p, v, a = trajectory(law, np.asarray(offset)[None, :], amplitude, frequency, np.array([tk]))
        p, v, a = p[0, 0], v[0, 0], a[0, 0]
        lam = robot.ik(p)
        if not np.all(np.isfinite(lam)):
            reach = False
            continue
        lamd = robot.ik_velocity(p, v)
        lamdd = robot.ik_acceleration(p, v, a)
        det = robot.inverse_dynamics_detail(p, v, a)
        uj, pj = robot.passive_joint_angles(p)
        d = robot.leg_distances(p)
        ok = ok and bool(robot.check(p).ok)
        vals = {"lamd": lamd, "lamdd": lamdd, "tau": det.tau, "F_Ay": det.rail_force[:, 0],
                "F_Az": det.rail_force[:, 1], "T_Ax": det.rail_torque[:, 0], "T_Ay": det.rail_torque[:, 1],
                "T_Az": det.rail_torque[:, 2], "U_force": det.ujoint_force_norm,
                "UB_force": det.platform_joint_force_norm}
        for k, x in vals.items():
            acc[k] = np.maximum(acc[k], np.abs(x))
        lam_min, lam_max = np.minimum(lam_min, lam), np.maximum(lam_max, lam)
        uj_max, pj_max = np.maximum(uj_max, uj), np.maximum(pj_max, pj)
        dmin = np.minimum(dmin, d)
    return {**acc, "lam_min": lam_min, "lam_max": lam_max, "ujoint_angle": uj_max, "platform_angle": pj_max,
            "leg_distance": dmin, "ok": ok and reach, "reach": reach}
