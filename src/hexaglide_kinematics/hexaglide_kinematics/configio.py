"""Config location and validation shared by every Hexaglide package.

Each file lives in the package that owns it (``src/<package>/config``, installed to ``share/<package>/config``);
``config/`` at the repository root links to all of them, so a source checkout has one place to look and edit.
Lookup order for a relative name: ``$HEXAGLIDE_CONFIG_DIR``, the repository's ``config/`` (when running from a
source checkout), then the ament share directories of the three packages.

Validation errors are :class:`ConfigError` and always name the dotted key and the expected value, e.g.
``hexaglide.yaml: geometry.rail_directions[2]: expected a unit vector (|u| = 1 +- 1e-6), got |u| = 0.5``.
"""
from __future__ import annotations

import copy
import math
import os
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import yaml

_PACKAGES = ("hexaglide_kinematics", "hexaglide_drivers", "hexaglide_hil")


class ConfigError(ValueError):
    """A configuration file is missing a key or holds a value outside what is allowed."""


def _repo_config_dir() -> Path | None:
    here = Path(os.path.realpath(__file__)).parent
    for parent in [here, *here.parents]:
        cand = parent / "config"
        if (cand / "hexaglide.yaml").is_file() and (parent / "src").is_dir():
            return cand
    return None


def config_dirs() -> list[Path]:
    """Directories searched for config files, in priority order."""
    dirs: list[Path] = []
    env = os.environ.get("HEXAGLIDE_CONFIG_DIR")
    if env:
        dirs.append(Path(env))
    repo = _repo_config_dir()
    if repo is not None:
        dirs.append(repo)
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if not prefix:
            continue
        for pkg in _PACKAGES:
            cand = Path(prefix) / "share" / pkg / "config"
            if cand.is_dir():
                dirs.append(cand)
    return dirs


def find_config(name: str | os.PathLike) -> Path:
    """Resolve a config file name (``"drives.yaml"``, ``"sea_states/jonswap_default.yaml"``) or a path."""
    p = Path(name)
    if p.is_absolute() or p.exists():
        if not p.is_file():
            raise ConfigError(f"{p}: config file not found")
        return p
    for d in config_dirs():
        if (d / p).is_file():
            return d / p
    raise ConfigError(f"{name}: config file not found in {[str(d) for d in config_dirs()]}")


def deep_merge(base: Mapping, over: Mapping) -> dict:
    """A copy of ``base`` with ``over`` merged in recursively (mappings merge, everything else replaces)."""
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def repo_root() -> Path | None:
    """The source checkout's root, or None for an installed package without the source tree."""
    repo = _repo_config_dir()
    return repo.parent if repo is not None else None


def load_yaml(name: str | os.PathLike) -> tuple[dict, Path]:
    """Load a YAML mapping; returns (data, resolved path)."""
    path = find_config(name)
    with open(path, "r", encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, dict):
        raise ConfigError(f"{path.name}: expected a mapping at the top level, got {type(data).__name__}")
    return data, path


class Section:
    """A validated view of a config mapping that names the full key path in every error."""

    def __init__(self, data: Mapping[str, Any], where: str, prefix: str = ""):
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where}: {prefix or '<root>'}: expected a mapping, got {data!r}")
        self.data = data
        self.where = where
        self.prefix = prefix

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def fail(self, name: str, expected: str, got: Any) -> ConfigError:
        return ConfigError(f"{self.where}: {self.key(name)}: expected {expected}, got {got!r}")

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = ...) -> Any:
        if name not in self.data:
            if default is ...:
                raise ConfigError(f"{self.where}: {self.key(name)}: missing required key")
            return default
        return self.data[name]

    def section(self, name: str, default: Any = ...) -> "Section":
        val = self.raw(name, default)
        return Section(val if val is not None else {}, self.where, self.key(name))

    def number(self, name: str, default: Any = ..., *, min: float | None = None, max: float | None = None,
               min_exclusive: bool = False) -> float:
        val = self.raw(name, default)
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise self.fail(name, "a finite number", val)
        if min is not None and (val < min or (min_exclusive and val == min)):
            raise self.fail(name, f"a number {'>' if min_exclusive else '>='} {min}", val)
        if max is not None and val > max:
            raise self.fail(name, f"a number <= {max}", val)
        return float(val)

    def integer(self, name: str, default: Any = ..., *, min: int | None = None, max: int | None = None) -> int:
        val = self.raw(name, default)
        if isinstance(val, bool) or not isinstance(val, int):
            raise self.fail(name, "an integer", val)
        if (min is not None and val < min) or (max is not None and val > max):
            raise self.fail(name, f"an integer in [{min}, {max}]", val)
        return int(val)

    def string(self, name: str, default: Any = ..., *, choices: Iterable[str] | None = None) -> str:
        val = self.raw(name, default)
        if not isinstance(val, str):
            raise self.fail(name, "a string", val)
        if choices is not None and val not in choices:
            raise self.fail(name, f"one of {sorted(choices)}", val)
        return val

    def boolean(self, name: str, default: Any = ...) -> bool:
        val = self.raw(name, default)
        if not isinstance(val, bool):
            raise self.fail(name, "true or false", val)
        return val

    def vector(self, name: str, length: int | None = None, default: Any = ...) -> list[float]:
        val = self.raw(name, default)
        if not isinstance(val, Sequence) or isinstance(val, str) or (length is not None and len(val) != length):
            raise self.fail(name, f"a list of {length if length is not None else 'N'} numbers", val)
        out = []
        for i, v in enumerate(val):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"{self.where}: {self.key(name)}[{i}]: expected a finite number, got {v!r}")
            out.append(float(v))
        return out

    def matrix(self, name: str, rows: int, cols: int, default: Any = ...) -> list[list[float]]:
        val = self.raw(name, default)
        if not isinstance(val, Sequence) or isinstance(val, str) or len(val) != rows:
            raise self.fail(name, f"a list of {rows} rows of {cols} numbers", val)
        sub = Section({f"{name}[{i}]": r for i, r in enumerate(val)}, self.where, self.prefix)
        return [sub.vector(f"{name}[{i}]", cols) for i in range(rows)]

    def per_item(self, name: str, count: int, default: Any = ...) -> list[Any]:
        """A list of exactly ``count`` entries (one per slider/chain)."""
        val = self.raw(name, default)
        if not isinstance(val, Sequence) or isinstance(val, str) or len(val) != count:
            raise self.fail(name, f"a list of {count} entries (one per chain)", val)
        return list(val)
