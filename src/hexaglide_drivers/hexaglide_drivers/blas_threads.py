"""Single-threaded BLAS for the processes that run small matrices periodically: the real-time children (core, mock
firmware) and the sea nodes.

OpenBLAS's worker threads compete with those loops on this 2-core machine (measured in ``sea_state``: one 6-point
evaluation of the sea state took 6-25 ms instead of 0.5 ms). The variables act only when they are set before numpy
is first imported, so this module imports nothing that imports numpy. A variable already set in the environment is
kept.
"""
from __future__ import annotations

import os
from typing import Mapping

SINGLE_THREADED_BLAS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def with_single_threaded_blas(env: Mapping[str, str] | None = None) -> dict[str, str]:
    """``env`` (default: this process's environment) with :data:`SINGLE_THREADED_BLAS` where not set: the
    environment of a child process."""
    out = dict(os.environ if env is None else env)
    for key, value in SINGLE_THREADED_BLAS.items():
        out.setdefault(key, value)
    return out


def use_single_threaded_blas() -> None:
    """The same for this process: call it before numpy is imported."""
    os.environ.update(with_single_threaded_blas())
