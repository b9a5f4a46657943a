"""Validated drive configuration (config/drives.yaml) for the master, the driver node and the mock drives."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hexaglide_kinematics.configio import ConfigError, Section, config_dirs, deep_merge, find_config, load_yaml

from .units import AxisScaling

N_AXES = 6
SLIDER_NAMES = [f"slider_{i + 1}" for i in range(N_AXES)]
EDS_NAME = "hexaglide_drive.eds"
BUS_INTERFACES = ("socketcan", "udp_multicast", "remote", "virtual")
#: default ``bus.port``: the hub's TCP port (remote) or the UDP port of the multicast group (udp_multicast)
DEFAULT_PORTS = {"remote": 54701, "udp_multicast": 43113}

# name -> (index, subindex, bits, struct format char, direction 'rx' master->drive / 'tx' drive->master)
PDO_OBJECTS: dict[str, tuple[int, int, int, str, str]] = {
    "controlword": (0x6040, 0, 16, "H", "rx"),
    "target_position": (0x607A, 0, 32, "i", "rx"),
    "ip_data": (0x60C1, 1, 32, "i", "rx"),
    "torque_offset": (0x60B2, 0, 16, "h", "rx"),
    "velocity_offset": (0x60B1, 0, 32, "i", "rx"),
    "statusword": (0x6041, 0, 16, "H", "tx"),
    "position_actual": (0x6064, 0, 32, "i", "tx"),
    "velocity_actual": (0x606C, 0, 32, "i", "tx"),
    "torque_actual": (0x6077, 0, 16, "h", "tx"),
    "following_error_actual": (0x60F4, 0, 32, "i", "tx"),
    "error_code": (0x603F, 0, 16, "H", "tx"),
    "mode_display": (0x6061, 0, 8, "b", "tx"),
}
INDEX_TO_NAME = {(v[0], v[1]): k for k, v in PDO_OBJECTS.items()}


@dataclass(frozen=True)
class BusConfig:
    interface: str
    channel: str
    host: str
    port: int
    bitrate: int
    max_load: float

    def can_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for ``can.Bus`` / ``canopen.Network.connect``."""
        if self.interface == "remote":
            return {"interface": "remote", "channel": f"ws://{self.host}:{self.port}/"}
        if self.interface == "udp_multicast":
            return {"interface": "udp_multicast", "channel": self.channel, "port": self.port, "fd": False}
        if self.interface == "virtual":
            return {"interface": "virtual", "channel": self.channel, "bitrate": self.bitrate}
        return {"interface": "socketcan", "channel": self.channel, "bitrate": self.bitrate}

    def describe(self) -> str:
        """One line for logs: interface, channel and bit rate."""
        if self.interface == "remote":
            return f"remote hub ws://{self.host}:{self.port}/ ({self.channel}, {self.bitrate} bit/s)"
        if self.interface == "udp_multicast":
            return f"udp_multicast {self.channel}:{self.port} in a private network namespace ({self.bitrate} bit/s)"
        return f"{self.interface} {self.channel} ({self.bitrate} bit/s)"


@dataclass(frozen=True)
class PdoEntry:
    name: str
    index: int
    subindex: int
    bits: int
    fmt: str


@dataclass(frozen=True)
class Identity:
    """Expected identity 0x1018 of one drive (None = not checked)."""

    vendor: int | None
    product: int | None
    revision: int | None
    serial: int | None

    def describe(self) -> str:
        return ", ".join(f"{k} 0x{v:08X}" for k, v in (("vendor", self.vendor), ("product", self.product),
                                                      ("revision", self.revision), ("serial", self.serial))
                         if v is not None) or "not checked"


@dataclass(frozen=True)
class HomingConfig:
    method: str                # 'absolute' | 'drive'
    drive_method: int
    search_speed: float
    zero_speed: float
    acceleration: float
    max_abs_error: float


@dataclass
class DriveConfig:
    """Everything the master needs, validated. Arrays are per axis, shape (6,)."""

    path: str
    bus: BusConfig
    cycle_period: float
    mode: str
    deadline_tolerance: float
    spin_margin: float
    max_missed_tpdo: int
    realtime_priority: int
    cpu_affinity: tuple[int, ...]
    lock_memory: bool
    gil_switch_interval: float
    initial_lead: float
    max_lead: float
    master_node_id: int
    master_heartbeat_period: float
    boot_timeout: float
    sdo_timeout: float
    state_timeout: float
    node_ids: list[int]
    names: list[str]
    heartbeat_period: float
    heartbeat_loss_factor: float
    master_heartbeat_timeout: float
    quick_stop_option: int
    fault_reaction_option: int | None
    abort_connection_option: int | None
    error_control: str
    eds: list[str]
    identity: list[Identity]
    quick_stop_deceleration: np.ndarray
    following_error_window: np.ndarray
    max_velocity: np.ndarray
    max_force: np.ndarray
    position_min: np.ndarray
    position_max: np.ndarray
    max_command_step_factor: float
    scaling: AxisScaling
    homing: HomingConfig
    rpdo: list[list[PdoEntry]]
    tpdo: list[list[PdoEntry]]
    mock: dict = field(default_factory=dict)
    raw: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.node_ids)

    @property
    def heartbeat_timeout(self) -> float:
        """Silence after which a drive counts as lost [s]."""
        return self.heartbeat_loss_factor * self.heartbeat_period

    def rpdo_names(self) -> set[str]:
        return {e.name for m in self.rpdo for e in m}

    def tpdo_names(self) -> set[str]:
        return {e.name for m in self.tpdo for e in m}


def per_axis(sec: Section, key: str, default: Any = ..., *, n: int = N_AXES, min: float | None = None,
             max: float | None = None, min_exclusive: bool = False) -> np.ndarray:
    """A scalar (broadcast to all axes) or a list of ``n`` numbers, each checked against the bounds."""
    val = sec.raw(key, default)
    vals = [val] * n if not isinstance(val, (list, tuple)) else list(val)
    if len(vals) != n:
        raise sec.fail(key, f"a number or a list of {n} numbers (one per slider)", val)
    out = []
    for i, v in enumerate(vals):
        sub = Section({f"{key}[{i}]": v}, sec.where, sec.prefix)
        out.append(sub.number(f"{key}[{i}]", min=min, max=max, min_exclusive=min_exclusive))
    return np.asarray(out, dtype=float)


@dataclass(frozen=True)
class RobotLimits:
    """The slider limits of the robot config (hexaglide.yaml ``limits``): the one source the drive limits derive
    from."""

    source: str
    slider_min: np.ndarray
    slider_max: np.ndarray
    slider_margin: float
    velocity_max: np.ndarray


def robot_limits(name: str = "hexaglide.yaml") -> RobotLimits:
    data, p = load_yaml(name)
    lim = Section(data, Path(p).name).section("limits")
    return RobotLimits(p.name, per_axis(lim, "slider_min"), per_axis(lim, "slider_max"),
                       lim.number("slider_margin", min=0.0), per_axis(lim, "slider_velocity_max", min=0.0,
                                                                          min_exclusive=True))


def drive_limits(d: Section, robot: RobotLimits) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position_min, position_max, max_velocity) of the drives: derived from the robot's limits unless drives.yaml
    sets them, and then checked against them.

    Derived: the software position limits 0x607D half a supervisor margin inside the stroke (between the commanded
    range, stroke - margin, and the end stops), the velocity limit 0x607F the robot's slider velocity limit. Given
    values must keep that order: inside the stroke, outside the commanded range, not below the velocity limit (a
    drive that clips a commanded motion is a following error, not a safety margin)."""
    half = 0.5 * robot.slider_margin
    pmin = robot.slider_min + half if d.raw("position_min", None) is None else per_axis(d, "position_min")
    pmax = robot.slider_max - half if d.raw("position_max", None) is None else per_axis(d, "position_max")
    vmax = robot.velocity_max if d.raw("max_velocity", None) is None else per_axis(d, "max_velocity", min=0.0,
                                                                                     min_exclusive=True)
    eps = 1e-9
    src = f"{robot.source} limits"
    if np.any(pmin < robot.slider_min - eps) or np.any(pmin > robot.slider_min + robot.slider_margin + eps):
        raise d.fail("position_min", f"values in [slider_min, slider_min + slider_margin] of {src} "
                     f"({robot.slider_min.tolist()}, margin {robot.slider_margin}), or null to derive them", pmin.tolist())
    if np.any(pmax > robot.slider_max + eps) or np.any(pmax < robot.slider_max - robot.slider_margin - eps):
        raise d.fail("position_max", f"values in [slider_max - slider_margin, slider_max] of {src} "
                     f"({robot.slider_max.tolist()}, margin {robot.slider_margin}), or null to derive them", pmax.tolist())
    if np.any(vmax < robot.velocity_max - eps):
        raise d.fail("max_velocity", f"values >= slider_velocity_max of {src} ({robot.velocity_max.tolist()}), or "
                     "null to derive them", vmax.tolist())
    return pmin, pmax, vmax


def _pdo_maps(sec: Section, key: str, direction: str, max_maps: int = 4) -> list[list[PdoEntry]]:
    raw = sec.raw(key)
    if not isinstance(raw, list) or not raw or len(raw) > max_maps:
        raise sec.fail(key, f"a list of 1..{max_maps} PDOs, each a list of object names", raw)
    maps = []
    for i, m in enumerate(raw):
        if not isinstance(m, list) or not m:
            raise ConfigError(f"{sec.where}: {sec.key(key)}[{i}]: expected a non-empty list of object names, got {m!r}")
        entries, bits = [], 0
        for j, name in enumerate(m):
            allowed = sorted(k for k, v in PDO_OBJECTS.items() if v[4] == direction)
            if name not in PDO_OBJECTS or PDO_OBJECTS[name][4] != direction:
                raise ConfigError(f"{sec.where}: {sec.key(key)}[{i}][{j}]: expected one of {allowed}, got {name!r}")
            idx, sub, nbits, fmt, _ = PDO_OBJECTS[name]
            entries.append(PdoEntry(name, idx, sub, nbits, fmt))
            bits += nbits
        if bits > 64:
            raise ConfigError(f"{sec.where}: {sec.key(key)}[{i}]: expected at most 8 data bytes per PDO, "
                              f"got {bits // 8} bytes ({', '.join(m)})")
        maps.append(entries)
    names = [e.name for mm in maps for e in mm]
    dup = {x for x in names if names.count(x) > 1}
    if dup:
        raise ConfigError(f"{sec.where}: {sec.key(key)}: expected each object mapped once, got {sorted(dup)} twice")
    return maps


def _cpu_list(sec: Section) -> tuple[int, ...]:
    raw = sec.raw("cpu_affinity", []) or []
    n = os.cpu_count() or 1
    if not isinstance(raw, list) or any(isinstance(x, bool) or not isinstance(x, int) or not 0 <= x < n for x in raw):
        raise sec.fail("cpu_affinity", f"a list of CPU numbers in 0..{n - 1} ([] = any CPU)", raw)
    return tuple(raw)


def parse_overrides(text: str) -> dict:
    """A YAML mapping given as a string (ROS parameter ``overrides``); '' -> {}."""
    if not text or not text.strip():
        return {}
    import yaml
    data = yaml.safe_load(text)
    if not isinstance(data, dict):
        raise ConfigError(f"parameter overrides: expected a YAML mapping like '{{cycle: {{period: 0.01}}}}', got {text!r}")
    return data


def load_drive_config(path: str | os.PathLike | None = None, overrides: Mapping[str, Any] | None = None) -> DriveConfig:
    """Load and validate config/drives.yaml (or ``path``); ``overrides`` is deep-merged over the YAML first."""
    data, p = load_yaml(path if path is not None else "drives.yaml")
    if overrides:
        data = deep_merge(data, overrides)
    where = Path(p).name
    root = Section(data, where)

    b = root.section("bus")
    interface = b.string("interface", choices=list(BUS_INTERFACES))
    host = b.string("host", "127.0.0.1")
    if interface == "remote" and host not in ("127.0.0.1", "localhost", "::1"):
        raise b.fail("host", "a loopback address (127.0.0.1): the CAN hub never leaves this machine", host)
    bus = BusConfig(interface=interface, channel=b.string("channel"), host=host,
                    port=b.integer("port", DEFAULT_PORTS.get(interface, 54701), min=1, max=65535),
                    bitrate=b.integer("bitrate", 1000000, min=10000, max=1000000),
                    max_load=b.number("max_load", 0.6, min=0.01, max=1.0))

    c = root.section("cycle")
    period = c.number("period", 0.004, min=0.0005, max=0.1)
    mode = c.string("mode", "csp", choices=["csp", "ip"])

    m = root.section("master")
    d = root.section("drives")
    node_ids = d.raw("node_ids")
    if (not isinstance(node_ids, list) or len(node_ids) != N_AXES
            or any(isinstance(x, bool) or not isinstance(x, int) or not 1 <= x <= 127 for x in node_ids)
            or len(set(node_ids)) != N_AXES):
        raise d.fail("node_ids", f"a list of {N_AXES} distinct node ids in 1..127", node_ids)
    master_id = m.integer("node_id", 127, min=1, max=127)
    if master_id in node_ids:
        raise m.fail("node_id", f"a node id not used by a drive {node_ids}", master_id)
    hb = d.number("heartbeat_period", 0.1, min=0.01, max=10.0)
    loss = d.number("heartbeat_loss_factor", 2.5, min=1.2, max=3.0)
    qso = d.integer("quick_stop_option", 6, min=0, max=8)
    fro = None if d.raw("fault_reaction_option", None) is None else d.integer("fault_reaction_option", min=0, max=4)
    aco = None if d.raw("abort_connection_option", None) is None else d.integer("abort_connection_option", min=0, max=3)
    eds = _per_node_eds(d, len(node_ids))
    identity = _identities(d, eds)
    robot = robot_limits(d.string("robot_config", "hexaglide.yaml"))
    pmin, pmax, vmax = drive_limits(d, robot)

    s = root.section("scaling")
    sign = per_axis(s, "sign", 1)
    if not np.all(np.isin(sign, (-1.0, 1.0))):
        raise s.fail("sign", "+1 or -1 per axis", list(sign))
    scaling = AxisScaling(
        feed_constant=per_axis(s, "feed_constant", min=1e-4, max=10.0),
        counts_per_rev=per_axis(s, "counts_per_rev", min=1, max=2 ** 31 - 1),
        gear_ratio=per_axis(s, "gear_ratio", 1.0, min=1e-3, max=1e3),
        sign=sign,
        offset=per_axis(s, "offset", 0, min=-(2 ** 31), max=2 ** 31 - 1),
        rated_torque=per_axis(s, "rated_torque", min=1e-3, max=1e4, min_exclusive=True),
    )
    for name, lim in (("position_min", pmin), ("position_max", pmax)):
        inc = pmin if name == "position_min" else pmax
        raw = np.rint(inc * scaling.inc_per_m + scaling.offset)
        if np.any(np.abs(raw) > 2 ** 31 - 1):
            raise d.fail(name, "a limit that fits an INTEGER32 position in increments", list(lim))

    h = root.section("homing")
    homing = HomingConfig(method=h.string("method", "absolute", choices=["absolute", "drive"]),
                          drive_method=h.integer("drive_method", 37, min=-128, max=127),
                          search_speed=h.number("search_speed", 0.02, min=0.0, min_exclusive=True),
                          zero_speed=h.number("zero_speed", 0.005, min=0.0, min_exclusive=True),
                          acceleration=h.number("acceleration", 0.5, min=0.0, min_exclusive=True),
                          max_abs_error=h.number("max_abs_error", 0.002, min=0.0))

    pd = root.section("pdo")
    rpdo = _pdo_maps(pd, "rpdo", "rx")
    tpdo = _pdo_maps(pd, "tpdo", "tx")
    rnames = {e.name for mm in rpdo for e in mm}
    tnames = {e.name for mm in tpdo for e in mm}
    need_target = "target_position" if mode == "csp" else "ip_data"
    for need in (need_target, "controlword"):
        if need not in rnames:
            raise pd.fail("rpdo", f"a mapping that contains {need!r} (cycle.mode = {mode})", pd.raw("rpdo"))
    for need in ("position_actual", "statusword"):
        if need not in tnames:
            raise pd.fail("tpdo", f"a mapping that contains {need!r}", pd.raw("tpdo"))

    mock = data.get("mock", {}) or {}
    if not isinstance(mock, dict):
        raise root.fail("mock", "a mapping", mock)

    return DriveConfig(
        path=str(p), bus=bus, cycle_period=period, mode=mode,
        deadline_tolerance=c.number("deadline_tolerance", 0.25, min=0.01, max=1.0),
        spin_margin=c.number("spin_margin", 0.0004, min=0.0, max=0.01),
        max_missed_tpdo=c.integer("max_missed_tpdo", 3, min=1, max=1000),
        realtime_priority=c.integer("realtime_priority", 0, min=0, max=99),
        cpu_affinity=_cpu_list(c),
        lock_memory=c.boolean("lock_memory", False),
        gil_switch_interval=c.number("gil_switch_interval", 0.0005, min=0.0, max=0.1),
        initial_lead=c.number("initial_lead", 0.25, min=0.0, max=0.9),
        max_lead=c.number("max_lead", 0.5, min=0.0, max=0.9),
        master_node_id=master_id,
        master_heartbeat_period=m.number("heartbeat_period", 0.1, min=0.01, max=10.0),
        boot_timeout=m.number("boot_timeout", 5.0, min=0.1),
        sdo_timeout=m.number("sdo_timeout", 0.5, min=0.01),
        state_timeout=m.number("state_timeout", 2.0, min=0.05),
        node_ids=list(node_ids), names=list(SLIDER_NAMES),
        heartbeat_period=hb, heartbeat_loss_factor=loss,
        master_heartbeat_timeout=d.number("master_heartbeat_timeout", 0.3, min=0.01, max=65.0),
        quick_stop_option=qso, fault_reaction_option=fro, abort_connection_option=aco,
        error_control=d.string("error_control", "auto", choices=["auto", "heartbeat", "guarding"]),
        eds=eds, identity=identity,
        quick_stop_deceleration=per_axis(d, "quick_stop_deceleration", 20.0, min=0.0, min_exclusive=True),
        following_error_window=per_axis(d, "following_error_window", 0.015, min=0.0, min_exclusive=True),
        max_velocity=vmax,
        max_force=per_axis(d, "max_force", min=0.0),
        position_min=pmin, position_max=pmax,
        max_command_step_factor=d.number("max_command_step_factor", 1.5, min=1.0),
        scaling=scaling, homing=homing, rpdo=rpdo, tpdo=tpdo, mock=mock, raw=data,
    )


def _per_node_eds(d: Section, n: int) -> list[str]:
    """drives.eds: one EDS/DCF for all drives or a list of ``n``; resolved to absolute paths."""
    raw = d.raw("eds", EDS_NAME)
    names = [raw] * n if isinstance(raw, str) else raw
    if not isinstance(names, list) or len(names) != n or not all(isinstance(x, str) and x for x in names):
        raise d.fail("eds", f"an EDS/DCF file name or a list of {n} (one per drive)", raw)
    out = []
    for i, name in enumerate(names):
        try:
            out.append(str(eds_path(name)))
        except FileNotFoundError as e:
            raise d.fail("eds" if isinstance(raw, str) else f"eds[{i}]", "an EDS/DCF in config/ or the package data "
                         f"({e})", name) from None
    return out


def _identities(d: Section, eds: list[str]) -> list[Identity]:
    """drives.identity: expected vendor / product / revision (default: the EDS DeviceInfo) and serial (optional);
    each a number, a list of one per drive, or null (not checked)."""
    sec = d.section("identity", {})
    n = len(eds)
    fields = {}
    for key in ("vendor", "product", "revision", "serial"):
        raw = sec.raw(key, "eds" if key != "serial" else None)
        vals = raw if isinstance(raw, list) else [raw] * n
        if len(vals) != n or not all(v is None or v == "eds" or (isinstance(v, int) and not isinstance(v, bool)
                                                                and 0 <= v <= 0xFFFFFFFF) for v in vals):
            raise sec.fail(key, f"a number 0..0xFFFFFFFF, null, or a list of {n}", raw)
        fields[key] = vals
    out = []
    for k, path in enumerate(eds):
        info = eds_device_info(path)
        val = {key: (info.get(key) if fields[key][k] == "eds" else fields[key][k]) for key in fields}
        out.append(Identity(**val))
    return out


def eds_device_info(path: str) -> dict[str, int | None]:
    """vendor / product / revision numbers of an EDS/DCF: its [DeviceInfo] section, else the default values of its
    identity object 0x1018 (None when neither gives one)."""
    import configparser
    cp = configparser.ConfigParser(strict=False, interpolation=None)
    cp.optionxform = str
    cp.read(path, encoding="utf-8")
    out: dict[str, int | None] = {}
    for sub, (key, option) in enumerate((("vendor", "VendorNumber"), ("product", "ProductNumber"),
                                         ("revision", "RevisionNumber")), 1):
        text = cp.get("DeviceInfo", option, fallback="").strip()
        if not text:
            section = next((s for s in cp.sections() if s.upper() == f"1018SUB{sub}"), None)
            text = cp.get(section, "DefaultValue", fallback="").strip() if section else ""
        try:
            out[key] = int(text, 0) if text else None
        except ValueError:
            out[key] = None
    return out


def ip_period_encoding(period: float) -> tuple[int, int]:
    """0x60C2 (value U8, index I8) with value * 10^index == period (exact to 1 us)."""
    for index in range(-3, -7, -1):
        value = period / (10.0 ** index)
        if abs(value - round(value)) < 1e-6 and 1 <= round(value) <= 255:
            return int(round(value)), index
    raise ConfigError(f"cycle.period: expected a period expressible as value (1..255) * 10^index, got {period!r}")


def eds_path(name: str = EDS_NAME) -> Path:
    """An EDS/DCF by name: an absolute path, a file in config/ (``drive_profiles/...``, found like every config
    file), or one shipped in the package data (source tree or ament share directory)."""
    p = Path(name)
    if p.is_absolute():
        if p.is_file():
            return p
        raise FileNotFoundError(f"{p} does not exist")
    try:
        return find_config(name)
    except ConfigError:
        pass
    here = Path(__file__).resolve().parent / "data" / name
    if here.is_file():
        return here
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        cand = Path(prefix) / "share" / "hexaglide_drivers" / "data" / name
        if prefix and cand.is_file():
            return cand
    raise FileNotFoundError(f"{name} not found in {[str(d) for d in config_dirs()]}, next to {__file__} nor in "
                            f"share/hexaglide_drivers/data")

