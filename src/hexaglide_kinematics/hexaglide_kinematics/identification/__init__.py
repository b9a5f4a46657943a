"""Identification of the payload and the drives from recorded data (plain numpy, no ROS; docs/identification.md).

* :mod:`.regressor` — the full-model inverse dynamics and the balance wrench are linear in the payload's 10
  inertial parameters and the drives' per-slider parameters: tau = tau_known + Y pi, balance = aero + Y_b pi;
* :mod:`.excitation` — a periodic Fourier-series platform trajectory optimised for the conditioning of Y, inside
  every limit;
* :mod:`.estimation` — weighted least squares with standard errors and the physical-consistency check.
"""
from .regressor import (N_DRIVE, N_PARAMS, N_PAYLOAD, PAYLOAD_NAMES, Regressor, drive_regressor,  # noqa: F401
                        param_names, payload_from_pi, pi_from_body, wrench_regressor)
