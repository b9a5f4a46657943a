"""Identification on the mock, end to end (docs/identification.md): figures for the identified-vs-true table, the
inertial-compensation residual before/after, the excitation's condition number and the time to identify.

    source scripts/env.sh
    .venv/bin/python bench/bench_identification.py --run --dir /tmp/ident      # two sessions + identify (~5 min)
    .venv/bin/python bench/bench_identification.py --bags A B --overlay A_overlay.yaml   # figures of two bags

--run: session A (config/session_identification.yaml: the mock has its own payload, friction and belt; the
controller runs config/controller.yaml + hexaglide.yaml), `identify A`, session B = A + `--overlay` (the identified
payload, command_lead, belt_stiffness). Both bags are then measured the same way:

* tracking: the mock's true carriage (mock/joint_states) through FK against the setpoint pose at the same time;
* compensation residual of a motion-only run: the balance minus the payload model's wrench on the measured
  platform state (identify_data's filtered series), as % of the balance's variation (RMS about its mean);
* the true servo lag: an in-process loop (Controller + SliderPlant with the mock's true parameters, no CAN, the
  CSP drive emulated as tests/test_controller_plant.py does) measured with identify's delay estimator.
The identify time is printed with `uptime` before and after (a figure taken at a load average > 1.5 is marked).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
LIB = REPO / "ros2_ws/install/hexaglide_hil/lib/hexaglide_hil"
SESSION = "session_identification.yaml"


def truth() -> dict:
    """The mock's true plant of session_identification.yaml (its mock overrides over drives.yaml)."""
    from hexaglide_drivers.config import load_drive_config, parse_overrides
    from hexaglide_drivers.plant import PlantParams
    from hexaglide_hil.bringup.hil_session import load_session_config
    from hexaglide_kinematics import load_robot
    cfg = load_session_config(SESSION)
    dcfg = load_drive_config(overrides=parse_overrides(cfg["mock_params"]["overrides"]))
    p = PlantParams.from_config(dcfg)
    robot = load_robot(p.robot_config)
    pl = robot.payload
    return {"robot": robot, "params": p, "dcfg": dcfg, "mass": pl.mass, "com": np.asarray(pl.com),
            "principal": np.linalg.eigvalsh(pl.inertia), "viscous": p.c_visc + p.c_motor, "coulomb": p.f_coul,
            "armature": p.m_motor, "belt": float(np.mean(p.k_belt))}


def true_servo_lag(t_true: dict, seconds: float = 16.0, dt: float = 0.004) -> float:
    """Servo lag of the true plant: Controller + SliderPlant in-process on the excitation (motor-side feedback, the
    drive's linear interpolation over one SYNC), D - T with D the delay of x_m behind the command."""
    from types import SimpleNamespace

    from hexaglide_drivers.cycle import CycleFeedback
    from hexaglide_drivers.plant import SliderPlant
    from hexaglide_hil.control.controller import Controller
    from hexaglide_hil.control.controller_config import load_controller_config
    from hexaglide_hil.control.supervisor import Setpoint
    from hexaglide_hil.sea.setpoint_sources import build_source
    from hexaglide_kinematics import load_robot
    robot = load_robot()
    plant = SliderPlant(t_true["params"], t_true["robot"])
    clock = SimpleNamespace(t=1000.0)
    ctl = Controller(robot, load_controller_config(), dt, clock=lambda: clock.t)
    src = build_source({"source": "identification", "duration": seconds + 4.0, "ramp_time": 2.0,
                        "identification": {"design": "identification/excitation.yaml"}}, robot)
    nsub = 4
    s = (np.arange(1, nsub + 1) / nsub)[:, None]
    fb = lambda: CycleFeedback.simulated(plant.xm, plant.vm, plant.force_mean)  # noqa: E731 - motor side, as a drive reads
    ctl.cycle(fb())
    assert ctl.arm()[0]
    t0, prev, rec = clock.t, plant.xm.copy(), []
    for k in range(int(seconds / dt)):
        if k % 5 == 0:
            tt = clock.t + np.arange(21) * 0.01
            p, tw, ac = src.sample(tt - t0)
            ctl.submit(Setpoint(clock.t, "hexaglide_base", tt, p, tw, ac, clock.t))
        f = fb()
        cmd = ctl.cycle(f)
        if ctl.state == "tracking":
            rec.append((clock.t, f.position.copy(), cmd.position.copy(), cmd.velocity.copy()))
        plant.step(dt, prev + (cmd.position - prev) * s, np.zeros((nsub, 6)), cmd.velocity, cmd.force,
                   np.ones(6, bool))
        prev = cmd.position.copy()
        clock.t += dt
    t = np.array([r[0] for r in rec])
    xm, xc, vc = (np.array([r[i] for r in rec]) for i in (1, 2, 3))
    d = _delay(t, xm, t, xc, vc)
    return d - dt


def _delay(t, xm, tc, xc, vc) -> float:
    from hexaglide_hil.recording.identify_data import Series
    from hexaglide_hil.recording.identify_fit import command_delay
    ser = Series(t, xm, xm, xm, xm, xm, xm, 0.0, 0.0, {"t": t, "motor": xm, "cmd_t": tc, "cmd": xc, "cmd_v": vc,
                                                       "window": (t[0], t[-1])})
    return command_delay(ser)[0]


def tracking(bag: str) -> tuple[np.ndarray, float]:
    """RMS TCP position error [m] (3,) and rotation error [rad] of the true carriage's FK against the setpoint,
    over the samples in the controller state 'tracking' (stalls under machine load are left out)."""
    from hexaglide_hil.recording.identify_data import _tracking_window, read_carriage
    from hexaglide_hil.recording.session_data import load_session
    from hexaglide_kinematics import load_robot
    from hexaglide_kinematics import rotations as rot
    s = load_session(bag, progress=False)
    t0, t1 = _tracking_window(s)
    tc, lc = read_carriage(bag)
    from hexaglide_hil.recording.session_data import states_at
    state = np.array(states_at(tc, list(zip(s.error[0], s.error_states))))
    keep = (tc > t0 + 1.0) & (tc < t1) & (state == "tracking")     # the controller's own 'tracking' samples only
    robot = load_robot()
    pose = robot.fk(lc[keep])
    ts, ps = s.setpoint
    sp = np.stack([np.interp(tc[keep], ts, ps[:, j]) for j in range(6)], -1)
    e = pose[:, :3] - sp[:, :3]
    r = rot.matrix_to_rotvec(rot.rpy_to_matrix(pose[:, 3:]) @ np.swapaxes(rot.rpy_to_matrix(sp[:, 3:]), -1, -2))
    return np.sqrt(np.mean(e ** 2, axis=0)), float(np.sqrt(np.mean(np.sum(r ** 2, axis=1))))


def compensation_residual(bag: str, pi_payload: np.ndarray, k_c: float) -> tuple[float, float]:
    """(% of the balance force variation left, % of the moment variation left) by the payload model pi_payload."""
    from hexaglide_hil.recording.identify_data import load
    from hexaglide_hil.recording.identify_fit import _parallel_filter, _shifted, balance_shift, platform_states
    from hexaglide_kinematics import load_robot
    from hexaglide_kinematics.identification import Regressor
    robot = load_robot()
    ser = load(bag, k_c)
    pose, twist, accel = platform_states(robot, ser)
    lp = _parallel_filter(ser)
    Yb = lp(Regressor(robot).balance(pose, twist, accel, "platform"))
    w = _shifted(ser, balance_shift(Yb, ser, lp.keep))[lp.keep]
    pi = np.zeros(Yb.shape[-1])
    pi[:10] = pi_payload
    res = w - Yb @ pi
    dev = w - w.mean(axis=0)
    f = np.sqrt(np.mean(res[:, :3] ** 2) / np.mean(dev[:, :3] ** 2))
    m = np.sqrt(np.mean(res[:, 3:] ** 2) / np.mean(dev[:, 3:] ** 2))
    return 100 * f, 100 * m


def uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def run_session(out: Path, name: str, extra: list[str]) -> Path:
    bags = out / name
    cmd = [str(LIB / "hil_session"), "--config", SESSION, "--bags-dir", str(bags), "--note", name, *extra]
    print("$", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, stdout=open(out / f"{name}.log", "w"), stderr=subprocess.STDOUT)
    return next(bags.iterdir())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", action="store_true", help="run session A, identify, session B with the overlay")
    ap.add_argument("--dir", default="/tmp/bench_identification")
    ap.add_argument("--bags", nargs=2, metavar=("A", "B"), help="evaluate two existing bags (A: config, B: overlay)")
    ap.add_argument("--overlay", default="", help="identify's overlay of A (with --bags)")
    a = ap.parse_args(argv)
    out = Path(a.dir)
    out.mkdir(parents=True, exist_ok=True)
    if a.run:
        bag_a = run_session(out, "A_config", [])
        print(uptime())
        t = time.perf_counter()
        subprocess.run([str(LIB / "identify"), str(bag_a), "--out", str(out / "identify")], check=True)
        print(f"identify wall time {time.perf_counter() - t:.1f} s; {uptime()}")
        overlay = out / "identify" / "overlay.yaml"
        bag_b = run_session(out, "B_overlay", ["--overlay", str(overlay)])
    elif a.bags:
        bag_a, bag_b, overlay = a.bags[0], a.bags[1], Path(a.overlay)
    else:
        ap.error("--run or --bags A B --overlay FILE")
    import yaml

    from hexaglide_hil.recording.identify import controller_values
    from hexaglide_kinematics.identification import Regressor
    from hexaglide_kinematics.identification.excitation import design_from_dict
    from hexaglide_kinematics.configio import load_yaml
    from hexaglide_kinematics import load_robot
    ov = yaml.safe_load(Path(overlay).read_text())
    tr = truth()
    print(f"\nexcitation: scaled condition number {design_from_dict(load_yaml('identification/excitation.yaml')[0]).condition:.3f} "
          f"(design), {ov['identification']['condition_number']:.3f} (session A, weighted, column-scaled)")
    pay, fr, idn = ov["payload"], ov["friction"], ov["identification"]
    se = ov["payload"]["pi_standard_error"]
    ident_principal = np.linalg.eigvalsh(np.asarray(pay["inertia"]))
    lag_true = true_servo_lag(tr)
    print("\n| quantity | true (mock) | identified | error | tolerance |\n|---|---|---|---|---|")
    print(f"| mass [kg] | {tr['mass']:.3f} | {pay['mass']:.3f} ± {se[0]:.3f} | "
          f"{100 * (pay['mass'] / tr['mass'] - 1):+.2f} % | 1 % |")
    for j, n in enumerate("xyz"):
        print(f"| COM {n} [mm] | {1e3 * tr['com'][j]:.1f} | {1e3 * pay['com'][j]:.1f} | "
              f"{1e3 * (pay['com'][j] - tr['com'][j]):+.1f} mm | 2 mm |")
    for j in range(3):
        print(f"| principal moment {j + 1} [kg m^2] | {tr['principal'][j]:.4f} | {ident_principal[j]:.4f} | "
              f"{100 * (ident_principal[j] / tr['principal'][j] - 1):+.1f} % | 5 % |")
    for key, unit in (("viscous", "N s/m"), ("coulomb", "N"), ("armature", "kg")):
        err = 100 * (np.asarray(fr[key]) / tr[key] - 1)
        print(f"| {key} [{unit}] (6 sliders) | {np.round(tr[key], 1).tolist()} | {np.round(fr[key], 1).tolist()} | "
              f"{np.round(err, 0).tolist()} % | {'10 %' if key != 'armature' else '-'} |")
    print(f"| servo lag [ms] | {1e3 * lag_true:.3f} (in-process) | {1e3 * idn['servo_lag_s']:.3f} | "
          f"{1e3 * (idn['servo_lag_s'] - lag_true):+.3f} ms | 0.5 ms |")
    kb = ov["controller"]["ros__parameters"].get("belt_stiffness")
    kb_txt = "n/a" if kb is None else f"{kb:.3g}"
    kb_err = "" if kb is None else f"{100 * (kb / tr['belt'] - 1):+.1f} %"
    print(f"| belt stiffness [N/m] | {tr['belt']:.3g} | {kb_txt} | {kb_err} | - |")
    robot = load_robot()
    pi_cfg = Regressor(robot).payload_pi()
    pi_id = np.asarray(pay["pi"])
    k_a = controller_values("controller.yaml")["belt_stiffness"]
    k_b = float(ov["controller"]["ros__parameters"].get("belt_stiffness", k_a))
    print("\ninertial-compensation residual (balance minus payload model, % of the balance's variation; force / moment)")
    for label, bag, k in (("A (config in the controller)", bag_a, k_a), ("B (overlay in the controller)", bag_b, k_b)):
        c = compensation_residual(str(bag), pi_cfg, k)
        i = compensation_residual(str(bag), pi_id, k)
        print(f"  session {label}: config payload {c[0]:.1f} % / {c[1]:.1f} %, identified payload {i[0]:.1f} % / "
              f"{i[1]:.1f} %")
    print("\ntracking (true carriage FK vs setpoint): RMS x, y, z [mm], rotation [mrad]")
    for label, bag in (("A config", bag_a), ("B overlay", bag_b)):
        e, r = tracking(str(bag))
        print(f"  {label}: {', '.join(f'{1e3 * x:.3f}' for x in e)} mm, {1e3 * r:.3f} mrad")
    print(f"\nload: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
