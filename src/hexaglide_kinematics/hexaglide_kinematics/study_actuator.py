"""Actuator check of the design study: does a catalogue linear axis carry what the study asks (thesis 4.4.2)?

A catalogue entry (``config/actuators/*.yaml``) gives stroke, max speed, max acceleration, max feed force and the
permissible carriage forces/moments. Each number is tagged ``source: datasheet`` or ``source: placeholder``; the
check reports the tag next to every verdict so a placeholder can never pass for a datasheet value.

Requirements per chain (from the study's overall maxima, Table 4-6 form):

- stroke: the rail travel envelope max(lambda) - min(lambda) over every law, point and instant (a single axis
  must reach all of them; eq. 4.2 per simulation is reported separately in the tables);
- speed, acceleration: max |lambda_dot|, max |lambda_ddot| (eq. 4.3);
- feed force: max |tau| (eq. 4.4);
- carriage loads: max |F_Ay|, |F_Az| (eq. 4.5), |T_Ax|, |T_Ay|, |T_Az| (eq. 4.6) against Fy, Fz, Mx, My, Mz;
- combined load (optional): Festo's comparison value fv = sum |F|/F_max + sum |M|/M_max <= 1, evaluated at
  every instant (simultaneous loads), its maximum over the study.

margin = 1 - required / allowed (0.25 = 25 % reserve; negative = overloaded).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .configio import ConfigError, Section, load_yaml

__all__ = ["CatalogueValue", "Actuator", "load_actuator", "check_actuator", "combined_weights",
           "combined_load_factor", "CRITERIA", "COMBINED_TERMS"]

# (catalogue key, study requirement key, label, unit)
CRITERIA: tuple[tuple[str, str, str, str], ...] = (
    ("stroke", "travel", "stroke (rail travel envelope)", "m"),
    ("max_speed", "lamd", "speed |lambda_dot|", "m/s"),
    ("max_acceleration", "lamdd", "acceleration |lambda_ddot|", "m/s^2"),
    ("max_feed_force", "tau", "feed force |tau|", "N"),
    ("max_force_y", "F_Ay", "carriage force |F_Ay|", "N"),
    ("max_force_z", "F_Az", "carriage force |F_Az|", "N"),
    ("max_moment_x", "T_Ax", "carriage moment |T_Ax|", "N m"),
    ("max_moment_y", "T_Ay", "carriage moment |T_Ay|", "N m"),
    ("max_moment_z", "T_Az", "carriage moment |T_Az|", "N m"),
)
# study load key -> catalogue key of the combined-load comparison value
COMBINED_TERMS: tuple[tuple[str, str], ...] = (
    ("F_Ay", "max_force_y"), ("F_Az", "max_force_z"),
    ("T_Ax", "max_moment_x"), ("T_Ay", "max_moment_y"), ("T_Az", "max_moment_z"),
)
_SOURCES = ("datasheet", "placeholder")


@dataclass(frozen=True)
class CatalogueValue:
    value: float
    unit: str
    source: str        # "datasheet" | "placeholder"
    note: str = ""


@dataclass(frozen=True)
class Actuator:
    name: str
    ref: str
    values: Mapping[str, CatalogueValue]
    combined_load: bool
    path: str

    def limit(self, key: str) -> float:
        return self.values[key].value

    @property
    def all_datasheet(self) -> bool:
        return all(v.source == "datasheet" for v in self.values.values())


def load_actuator(name: str = "actuators/festo_egc_80_tb_kf.yaml") -> Actuator:
    """Load and validate a catalogue entry; errors name the key and the expected value."""
    data, path = load_yaml(name)
    top = Section(data, path.name)
    sec = top.section("actuator")
    values: dict[str, CatalogueValue] = {}
    for key, _req, _label, unit in CRITERIA:
        entry = sec.section(key)
        v = entry.number("value", min=0.0, min_exclusive=True)
        src = entry.string("source", choices=_SOURCES)
        u = entry.string("unit", unit)
        if u.replace(" ", "") != unit.replace(" ", ""):
            raise entry.fail("unit", f"'{unit}' (SI)", u)
        values[key] = CatalogueValue(v, unit, src, str(entry.raw("note", "")))
    if sec.has("feed_constant"):
        entry = sec.section("feed_constant")
        values["feed_constant"] = CatalogueValue(entry.number("value", min=0.0, min_exclusive=True), "m/rev",
                                                 entry.string("source", choices=_SOURCES),
                                                 str(entry.raw("note", "")))
    return Actuator(sec.string("name"), str(sec.raw("ref", "")), values, sec.boolean("combined_load", True),
                    str(path))


def combined_weights(act: Actuator) -> np.ndarray:
    """(5,) weights of fv = sum_k w_k |load_k| for the loads of COMBINED_TERMS (F_Ay, F_Az, T_Ax, T_Ay, T_Az)."""
    return np.array([1.0 / act.limit(ck) for _, ck in COMBINED_TERMS])


def combined_load_factor(act: Actuator, loads: Mapping[str, np.ndarray]) -> np.ndarray:
    """fv = |F_Ay|/Fy + |F_Az|/Fz + |T_Ax|/Mx + |T_Ay|/My + |T_Az|/Mz at each instant (same shape as the loads)."""
    out = None
    for lk, ck in COMBINED_TERMS:
        term = np.abs(loads[lk]) / act.limit(ck)
        out = term if out is None else out + term
    return out


def check_actuator(act: Actuator, required: Mapping[str, Any], combined: Any = None) -> list[dict]:
    """Pass/fail per chain and criterion.

    required: study key (travel, lamd, lamdd, tau, F_Ay, ...) -> (6,) per-chain requirement.
    combined: (6,) max simultaneous comparison value fv, or None (then the conservative sum of the separate
    maxima is reported instead, marked ``simultaneous=False``).
    """
    rows: list[dict] = []
    for key, req_key, label, unit in CRITERIA:
        if req_key not in required:
            raise ConfigError(f"actuator check: the study produced no requirement {req_key!r}")
        need = np.asarray(required[req_key], dtype=float)
        cv = act.values[key]
        for i, r in enumerate(need):
            ok = bool(np.isfinite(r) and r <= cv.value)
            rows.append({"chain": i + 1, "criterion": key, "label": label, "unit": unit, "required": float(r),
                         "allowed": cv.value, "margin": float(1.0 - r / cv.value) if np.isfinite(r) else float("nan"),
                         "pass": ok, "source": cv.source})
    if act.combined_load:
        if combined is not None:
            fv = np.asarray(combined, dtype=float)
            simultaneous = True
        else:
            fv = sum(np.asarray(required[lk], dtype=float) / act.limit(ck) for lk, ck in COMBINED_TERMS)
            simultaneous = False
        src = "placeholder" if any(act.values[ck].source != "datasheet" for _, ck in COMBINED_TERMS) else "datasheet"
        for i, r in enumerate(fv):
            rows.append({"chain": i + 1, "criterion": "combined_load",
                         "label": "combined load fv" + (" (simultaneous)" if simultaneous else
                                                        " (sum of separate maxima, conservative)"),
                         "unit": "-", "required": float(r), "allowed": 1.0, "margin": float(1.0 - r),
                         "pass": bool(np.isfinite(r) and r <= 1.0), "source": src})
    return rows
