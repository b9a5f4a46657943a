"""The sea model node's /diagnostics status ``hexaglide/sea_model`` (docs/sea_model.md "Diagnostics"): ERROR at a
safe stop, WARN while the supervisor damps, the setpoints are clamped, the wrench is stale or the loop delay leaves
half its margin; the keys include the loop account the session summary reads."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

DIAG_NAME = "hexaglide/sea_model"


def sea_model_status(node: Any) -> DiagnosticStatus:
    """The status of a :class:`.sea_model_node.SeaModelNode` now."""
    st = DiagnosticStatus()
    st.name = DIAG_NAME
    st.hardware_id = "hexaglide"
    mode = node.sea.mode
    sup = node.sea.supervisor
    margin_ok = not (math.isfinite(node.delay_margin) and math.isfinite(node.loop_delay)
                     and node.loop_delay > 0.5 * node.delay_margin * node.nominal_loop_delay)
    if mode != "running":
        st.level = DiagnosticStatus.ERROR
        st.message = f"safe stop ({mode}): {node.sea.diverged_reason}"
    elif sup is not None and sup.state == "damping":
        st.level = DiagnosticStatus.WARN
        st.message = sup.reason
    elif node.sea.clamp_count > 0:
        st.level = DiagnosticStatus.WARN
        st.message = f"setpoints clamped: {node.last_clamp_reason}"
    elif node.cfg.aero_enabled and node.sea.aero_stale:
        st.level = DiagnosticStatus.WARN
        st.message = "no fresh balance wrench: aerodynamic input 0"
    elif not margin_ok:
        st.level = DiagnosticStatus.WARN
        st.message = (f"measured loop delay {1e3 * node.loop_delay:.1f} ms beyond half the analysed limit "
                      f"{1e3 * node.delay_margin * node.nominal_loop_delay:.1f} ms (delay margin below 2x)")
    elif sup is not None and sup.reason:
        st.level = DiagnosticStatus.WARN
        st.message = sup.reason
    else:
        st.level = DiagnosticStatus.OK
        st.message = "running, loop closed" if node.loop_status.state == "closed" else \
            f"running, loop open: {node.loop_why}"
    kv = dict(node.sea.status())
    kv.update(node.loop_status.status())
    kv.update({
        "loop_open_now": node.loop_why,
        "wrench_samples": str(node.n_wrench), "wrench_rejected": str(node.n_wrench_rejected),
        "aero_clipped": str(node.intake.n_clipped), "aero_samples_held": str(node.intake.n_held),
        "aero_spikes": str(node.intake.n_spikes), "command_impulses": str(node.intake.n_impulses),
        "wrench_age_s": f"{node.wrench_age:.4f}", "inertial_compensation_source": node.intake.source,
        "payload_source": node.payload.source,
        "measured_lag_s": "n/a" if node.lag.lag is None else f"{node.lag.lag:.4f}",
        "servo_lag_s": f"{node.intake.servo_lag:.4f}",
        "wrench_timing_s": "n/a" if node.timing_cmd.lag is None else f"{node.timing_cmd.lag:.4f}",
        "wrench_timing_residual": f"{node.timing_cmd.residual:.3f}",
        "rig_lag_s": "n/a" if node.timing_pub.lag is None else f"{node.timing_pub.lag:.4f}",
        "wrench_apply_delay_s": (f"{np.median(node.intake.apply_delays):.4f}" if node.intake.apply_delays
                                 else "n/a"),
        "loop_delay_s": f"{node.loop_delay:.4f}",
        "loop_delay_limit_s": f"{node.delay_margin * node.nominal_loop_delay:.4f}",
        "overruns": str(node.overruns), "inertial_loop_gain": f"{node.loop_gain:.3f}",
        "aero_filter_delay_s": f"{node.sea.filter_delay:.4f}",
        "tick_compute_mean_us": f"{1e6 * node.step_time_sum / max(node.step_count, 1):.1f}",
        "tick_compute_max_us": f"{1e6 * node.step_time_max:.1f}",
        "callback_max_ms": " ".join(f"{k} {1e3 * v:.1f}" for k, v in sorted(node.cb_max.items())),
        "publish_gap_max_s": f"{node.publish_gap_max:.4f}",
        "aero_wrench_model": " ".join(f"{v:.4g}" for v in node.last_aero),
    })
    st.values = [KeyValue(key=k, value=v) for k, v in kv.items()]
    return st
