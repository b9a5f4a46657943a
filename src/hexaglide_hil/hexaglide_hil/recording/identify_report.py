"""The report of an identification (`identify`): Markdown tables of the estimates with their standard errors, the
consistency check, timing and belt, and PNG plots of the measured against the model's slider forces and balance
wrench with their residuals (docs/identification.md)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hexaglide_kinematics.identification import param_names

WRENCH = ("Fx [N]", "Fy [N]", "Fz [N]", "Mx [N m]", "My [N m]", "Mz [N m]")


def _plot(path: Path, t: np.ndarray, meas: np.ndarray, model: np.ndarray, labels, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(6, 2, figsize=(13, 13), sharex="col", gridspec_kw={"width_ratios": [3, 1]})
    for j in range(6):
        ax, ah = axes[j]
        ax.plot(t, meas[:, j], lw=0.8, label="measured (filtered)")
        ax.plot(t, model[:, j], lw=0.8, label="model (identified)")
        ax.plot(t, meas[:, j] - model[:, j], lw=0.6, color="k", label="residual")
        ax.set_ylabel(labels[j])
        ah.hist(meas[:, j] - model[:, j], bins=60, color="0.4")
        ah.set_yticks([])
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[0, 0].set_title(title)
    axes[0, 1].set_title("residual")
    axes[-1, 0].set_xlabel("bag time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_report(res: dict, out: Path, plots: bool = True) -> Path:
    """report.md (+ forces.png, balance.png) of ``identify``'s result ``res`` into ``out``; returns the .md path."""
    fit, est, ser = res["fit"], res["fit"].estimate, res["series"]
    chk = fit.check
    lines = [f"# Identification of {Path(res['bag']).name}", "",
             f"{res['duration']:.1f} s of data (tracking), grid {ser.t.size} samples; identified in "
             f"{res['seconds']:.1f} s. Condition number of the weighted, column-scaled regressor: "
             f"{est.condition:.3g}.", "", "## Payload (TCP reference, platform frame)", "",
             "| parameter | estimate | standard error |", "|---|---|---|"]
    names = param_names()
    for i in range(10):
        lines.append(f"| {names[i]} | {est.pi[i]:.5g} | {est.se[i]:.2g} |")
    lines += ["", f"Mass {chk.mass:.4g} kg, COM [{', '.join(f'{x:.4f}' for x in chk.com)}] m, principal moments "
              f"about the COM [{', '.join(f'{x:.4g}' for x in chk.principal)}] kg m^2.",
              "", "Physical consistency: " + ("positive mass, positive-definite inertia, triangle inequalities hold."
                                              if chk.ok else "NOT consistent: " + "; ".join(chk.problems)),
              "", "## Drives (per slider)", "", "| slider | armature [kg] | viscous [N s/m] | Coulomb [N] |",
              "|---|---|---|---|"]
    for i in range(6):
        lines.append(f"| {i + 1} | {est.pi[10 + i]:.3g} ± {est.se[10 + i]:.2g} | {est.pi[16 + i]:.3g} ± "
                     f"{est.se[16 + i]:.2g} | {est.pi[22 + i]:.3g} ± {est.se[22 + i]:.2g} |")
    belt = res["belt"]
    lines += ["", "## Timing and belt", "",
              f"- command -> feedback delay in the records: {res['delay'] * 1e3:.3f} ms (residual "
              f"{res['delay_rms'] * 1e6:.0f} um); SYNC period {res['sync_period'] * 1e3:.3g} ms",
              f"- servo lag (delay - 2 SYNC periods): {res['servo_lag'] * 1e3:.3f} ms -> command_lead "
              f"{res['command_lead'] * 1e3:.3f} ms",
              "- belt stiffness: " + ("not determined (no carriage-side position recorded)" if belt is None else
                                      f"{belt[0]:.4g} ± {belt[1]:.2g} N/m (per slider "
                                      f"{', '.join(f'{k:.3g}' for k in belt[2])})"),
              f"- balance samples read {fit.wrench_shift * 1e3:.2f} ms after the slider state they measure",
              f"- measured motor force read {fit.force_shift * 1e3:.2f} ms after the slider state it goes with "
              f"(the drive's torque actual filter)", "",
              "## Residuals (RMS per block, the weights' noise levels)", "", "| block | rows | RMS |", "|---|---|---|"]
    for k, v in est.sigma.items():
        lines.append(f"| {k} | {est.rows[k]} | {v:.3g} |")
    if plots:
        m = fit.model
        _plot(out / "forces.png", m["t"], m["force"], m["force_model"], [f"slider_{i + 1} [N]" for i in range(6)],
              "slider forces: measured motor force vs tau_known + Y pi")
        lines += ["", "![slider forces](forces.png)"]
        if "wrench" in m:
            _plot(out / "balance.png", m["t"], m["wrench"], m["wrench_model"], WRENCH,
                  "balance wrench (platform axes, about the TCP): measured vs Y_b pi")
            lines += ["", "![balance wrench](balance.png)"]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
