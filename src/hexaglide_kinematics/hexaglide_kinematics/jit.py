"""The ``kernel`` decorator: numba ``njit`` with a cache that knows every kernel source, and its fallbacks.

One source of truth: a kernel is a plain Python function (``math`` and array indexing only). ``kernel`` compiles it
with numba in nopython mode; with ``NUMBA_DISABLE_JIT=1`` numba hands the function back unchanged and the same code
runs as plain Python (the reference the tests compare against, docs/physics.md "Compiled kernels").

Compiled code is cached on disk (numba's ``cache=True`` locations: ``NUMBA_CACHE_DIR``, the source tree's
``__pycache__``, the user cache). numba stamps a cache entry with its own source file only, so a kernel that inlined
a helper from another file would keep the old helper after an edit; here every entry is stamped with the content
of all files in ``kernels/`` as well.

- No writable cache directory (a system install): the kernels compile at start-up (``warmup()``), one warning.
- numba not installed: the kernels run as plain Python (about 100x slower), one warning.
"""
from __future__ import annotations

import hashlib
import logging
import os
import warnings
from pathlib import Path
from typing import Any, Callable, TypeVar

try:
    import numba
    from numba.core import caching as _caching
    from numba.core.dispatcher import Dispatcher
except ImportError:  # plain-Python kernels
    numba = None

F = TypeVar("F", bound=Callable[..., Any])
KERNEL_DIR = Path(__file__).resolve().parent / "kernels"
log = logging.getLogger("hexaglide_kinematics.kernels")


class KernelCacheWarning(RuntimeWarning):
    """The compiled kernels cannot be cached (or compiled): start-up takes longer, results are the same."""


_STATUS: dict[str, Any] = {"compiled": numba is not None and os.environ.get("NUMBA_DISABLE_JIT", "0") in ("", "0"),
                           "cache": None, "note": ""}


def _say_once(note: str) -> None:
    if _STATUS["note"]:
        return
    _STATUS["note"] = note
    log.warning(note)
    warnings.warn(note, KernelCacheWarning, stacklevel=3)


def kernel_status() -> dict[str, Any]:
    """compiled (bool), cache (directory of the first cached kernel or None), note (why not, once)."""
    return dict(_STATUS)


def source_stamp(directory: Path = KERNEL_DIR) -> str:
    """sha256 of the name and content of every .py file in ``directory`` (the kernels' cache stamp)."""
    h = hashlib.sha256()
    for path in sorted(Path(directory).glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


if numba is not None:
    _STAMP = source_stamp()

    class _KernelSourceStamp:
        """Locator mixin: numba's stamp of the function's own file plus the content of every kernel source."""

        def get_source_stamp(self):
            return (super().get_source_stamp(), _STAMP)

    _LOCATORS = [type(f"Kernel{base.__name__}", (_KernelSourceStamp, base), {})
                 for base in (_caching.UserProvidedCacheLocator, _caching.InTreeCacheLocator,
                              _caching.UserWideCacheLocator)]

    class _KernelCacheImpl(_caching.CompileResultCacheImpl):
        _locator_classes = _LOCATORS

    class _KernelCache(_caching.FunctionCache):
        _impl_class = _KernelCacheImpl


def kernel(fn: F | None = None, *, inline: bool = False):
    """Compile ``fn`` with numba, cached on disk: nopython, numpy error model (x/0 gives inf/nan like numpy), FMA
    contraction allowed (results differ from the plain-Python path by rounding only, ~1e-16 relative); no other
    fast-math, so NaN and inf keep their meaning. ``@kernel(inline=True)``: a small helper that numba inlines into
    every caller (per-chain terms of the hot loops)."""
    if fn is None:
        return lambda f: kernel(f, inline=inline)
    if numba is None:
        _say_once("numba is not installed: the physics-core kernels run as plain Python (about 100x slower); "
                  "pip install numba (requirements.lock)")
        return fn
    disp = numba.njit(cache=False, error_model="numpy", fastmath={"contract"},
                      inline="always" if inline else "never")(fn)
    if not isinstance(disp, Dispatcher):          # NUMBA_DISABLE_JIT=1: numba returned fn itself
        return disp
    try:
        disp._cache = _KernelCache(fn)            # what Dispatcher.enable_caching() does, with the stamp above
        if _STATUS["cache"] is None:
            _STATUS["cache"] = disp._cache.cache_path
    except RuntimeError as exc:                   # no writable cache location
        _say_once(f"no writable numba cache directory ({exc}); the physics-core kernels compile at every "
                  f"start-up (hexaglide_kinematics.warmup(), ~1 min on 2 cores) instead of loading in ~1 s. "
                  f"Set NUMBA_CACHE_DIR to a writable directory to cache them.")
    return disp  # type: ignore[return-value]


def dispatchers(*modules: Any) -> dict[str, Any]:
    """name -> numba dispatcher of every compiled kernel in ``modules`` (empty in plain-Python mode)."""
    if numba is None:
        return {}
    return {f"{m.__name__.rsplit('.', 1)[-1]}.{k}": v for m in modules for k, v in vars(m).items()
            if isinstance(v, Dispatcher)}
