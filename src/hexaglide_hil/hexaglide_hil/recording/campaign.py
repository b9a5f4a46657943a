"""Campaign metadata of a recorded session: what a test engineer needs to know which runs are comparable.

Stored by the recorder as string key/values (rosbag2 ``custom_data`` is a map of strings) in ``metadata.yaml``,
in every MCAP file's ``rosbag2`` record and in an MCAP Metadata record named :data:`RECORD` (written when the
file opens and again whenever the information changes, so a bag recovered by ``reindex`` after a SIGKILL keeps it).

Keys (:data:`KEYS`): ``note`` (operator's free text), ``git_revision`` (``git describe --always --dirty`` of the
checkout the recorder runs from), ``robot_config`` / ``robot_config_hash`` (sha256 of the canonical JSON of the
merged robot config mapping: insensitive to comments and formatting, sensitive to every value),
``sea_state`` (JSON of the sea-state spec: given as a parameter, or the parameters of the running ``sea_state`` /
``sea_model`` node fetched through its parameter services), ``sea_state_seed``, ``sea_state_origin``,
``started_utc``; plus any key of the ``campaign_metadata`` mapping. No ROS import at module level: ``report`` uses
:func:`read_campaign` on a laptop too.
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional

import yaml

from hexaglide_kinematics.ros_node import flatten

from .bagio import CUSTOM_DATA_RECORD as RECORD
KEYS = ('note', 'git_revision', 'robot_config', 'robot_config_hash', 'sea_state', 'sea_state_seed',
        'sea_state_origin', 'started_utc')
#: keys that make two sessions not comparable when they differ (report warns)
COMPARABILITY_KEYS = ('robot_config_hash', 'sea_state_seed', 'sea_state')
SEA_NODES = ('sea_state', 'sea_model')


class CampaignError(ValueError):
    """A campaign metadata parameter cannot be parsed (the message names the parameter)."""


# ---------------------------------------------------------------------------------------------------------
# values
# ---------------------------------------------------------------------------------------------------------

def as_text(value: Any) -> str:
    """A custom_data value: strings as they are, everything else as compact sorted JSON."""
    if isinstance(value, str):
        return value
    return json.dumps(value, sort_keys=True, separators=(',', ':'), default=str)


def parse_mapping(text: str, name: str) -> dict[str, Any]:
    """A JSON or YAML mapping given as a parameter string ('' -> {})."""
    if not text or not text.strip():
        return {}
    try:
        data = yaml.safe_load(text)        # JSON is YAML
    except yaml.YAMLError as exc:
        raise CampaignError(f'{name}: not a JSON/YAML mapping ({str(exc).splitlines()[0]})') from None
    if not isinstance(data, dict):
        raise CampaignError(f'{name}: expected a JSON/YAML mapping, got {type(data).__name__}: {text[:80]!r}')
    return {str(k): v for k, v in data.items()}


def git_revision(start: Optional[os.PathLike | str] = None) -> str:
    """``git describe --always --dirty --abbrev=40`` of the checkout holding `start` (default: this module, then
    the working directory); 'unknown (...)' when neither is in a git checkout."""
    cands = [Path(start)] if start else [Path(__file__).resolve().parent, Path.cwd()]
    last = 'no git checkout'
    for where in cands:
        try:
            res = subprocess.run(['git', '-C', str(where), 'describe', '--always', '--dirty', '--abbrev=40'],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=10)
        except (OSError, subprocess.TimeoutExpired) as exc:
            last = f'git not runnable: {exc}'
            continue
        if res.returncode == 0 and res.stdout.strip():
            return res.stdout.strip()
        last = (res.stderr.strip().splitlines() or ['no git checkout'])[0]
    return f'unknown ({last})'


def _merged_robot_config(name: str | os.PathLike, depth: int = 0) -> tuple[dict, Path]:
    """The robot config mapping with its ``base:`` include merged in (the rule hexaglide_kinematics.load_robot
    applies)."""
    from hexaglide_kinematics.configio import ConfigError, deep_merge, load_yaml
    data, resolved = load_yaml(name)
    if 'base' in data:
        if depth > 4:
            raise ConfigError(f'{resolved.name}: base: include chain too deep')
        base_name = data['base']
        base_path = resolved.parent / str(base_name)
        base, _ = _merged_robot_config(base_path if base_path.is_file() else base_name, depth + 1)
        data = deep_merge(base, {k: v for k, v in data.items() if k != 'base'})
    return data, resolved


def robot_config_hash(config: str | os.PathLike | None = None) -> tuple[str, str]:
    """(resolved path, 'sha256:<hex>') of a robot config (default hexaglide.yaml, looked up like load_robot)."""
    data, resolved = _merged_robot_config(config or 'hexaglide.yaml')
    canon = json.dumps(data, sort_keys=True, separators=(',', ':'), default=str)
    return str(resolved), 'sha256:' + hashlib.sha256(canon.encode()).hexdigest()


def seed_of(spec: Mapping[str, Any]) -> str:
    """The random seed of a sea-state spec (flat dotted keys or nested): '<source>.seed' when the spec names its
    source, else the first key ending in 'seed' ('' when there is none, e.g. a regular wave)."""
    flat = flatten(spec)
    source = flat.get('source')
    if isinstance(source, str) and f'{source}.seed' in flat:
        return str(flat[f'{source}.seed'])
    if isinstance(source, str) and source not in ('jonswap',) and 'jonswap.seed' in flat:
        return ''            # a motion law / regular wave / CSV: the jonswap default seed is not in use
    for k in sorted(flat):
        if k == 'seed' or k.endswith('.seed'):
            return str(flat[k])
    return ''


# ---------------------------------------------------------------------------------------------------------
# building the record
# ---------------------------------------------------------------------------------------------------------

def build(note: str = '', campaign_metadata: str = '', git_rev: str = '', robot_config: str = '',
          sea_state: str = '', session: str = '', now: Optional[float] = None,
          revision: Callable[[], str] = git_revision) -> dict[str, str]:
    """The campaign custom_data from the recorder parameters. Precedence: explicit parameter > the key in
    ``campaign_metadata`` > auto-detected (git revision, default robot config)."""
    extra = parse_mapping(campaign_metadata, 'campaign_metadata')
    out: dict[str, str] = {k: as_text(v) for k, v in extra.items()}
    if note:
        out['note'] = note
    out.setdefault('note', '')
    if git_rev:
        out['git_revision'] = git_rev
    elif not out.get('git_revision'):
        out['git_revision'] = revision()
    cfg = robot_config or out.get('robot_config', '')
    try:
        path, digest = robot_config_hash(cfg or None)
        out['robot_config'], out['robot_config_hash'] = path, digest
    except Exception as exc:  # noqa: BLE001 - ConfigError, OSError, ImportError: say why there is no hash
        out['robot_config'] = cfg or 'hexaglide.yaml'
        out['robot_config_hash'] = f'unknown ({exc})'
    spec_text = sea_state or out.get('sea_state', '')
    if spec_text:
        spec = parse_mapping(spec_text, 'sea_state')
        out['sea_state'] = as_text(spec)
        out.setdefault('sea_state_seed', seed_of(spec))
        if 'sea_state_seed' in extra and not sea_state:
            out['sea_state_seed'] = as_text(extra['sea_state_seed'])
        out['sea_state_origin'] = 'parameter sea_state' if sea_state else 'campaign_metadata'
    out['started_utc'] = time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime(now))
    if session:
        out['session'] = session
    return out


def with_sea_state(campaign: Mapping[str, str], node_name: str, params: Mapping[str, Any]) -> dict[str, str]:
    """`campaign` plus the sea-state spec taken from a sea-state node's parameters (only when none was given).
    A named preset file is resolved and embedded (its content is the spec the node merged its parameters into)."""
    out = dict(campaign)
    if out.get('sea_state'):
        return out
    spec = {k: v for k, v in params.items() if k not in ('use_sim_time', 'start_type_description_service')}
    preset = spec.get('preset')
    if isinstance(preset, str) and preset:
        try:
            from hexaglide_kinematics.configio import load_yaml
            data, path = load_yaml(preset if '/' in preset or preset.endswith('.yaml')
                                   else f'sea_states/{preset}.yaml')
            spec['preset_file'] = str(path)
            spec['preset_content'] = data.get('sea_state', data)
        except Exception as exc:  # noqa: BLE001 - keep the parameters; say the preset was not readable
            spec['preset_content'] = f'not readable here: {exc}'
    out['sea_state'] = as_text(spec)
    seed = seed_of(spec)
    if not seed and isinstance(spec.get('preset_content'), Mapping):
        seed = seed_of(spec['preset_content'])
    out['sea_state_seed'] = seed
    out['sea_state_origin'] = f'parameters of node {node_name}'
    return out


# ---------------------------------------------------------------------------------------------------------
# the live sea-state node (recorder side)
# ---------------------------------------------------------------------------------------------------------

class SeaStateProbe:
    """Fetches all parameters of the first sea-state node (``sea_state`` / ``sea_model``) that appears in the
    graph, once, through its parameter services; calls ``on_params(node_name, {name: value})``."""

    def __init__(self, node: Any, names: Iterable[str], on_params: Callable[[str, dict[str, Any]], None]):
        self.node = node
        self.names = tuple(n.strip('/') for n in names if n)
        self.on_params = on_params
        self.done = not self.names
        self._client: Any = None
        self._target = ''
        self._pending = False

    def poll(self) -> None:
        """Call periodically (discovery timer): finds the node and starts the asynchronous fetch."""
        if self.done or self._pending:
            return
        found = [(n, ns) for n, ns in self.node.get_node_names_and_namespaces() if n in self.names]
        if not found:
            return
        from rclpy.parameter_client import AsyncParameterClient
        name, ns = found[0]
        self._target = (ns.rstrip('/') + '/' + name) if ns and ns != '/' else '/' + name
        if self._client is None:
            self._client = AsyncParameterClient(self.node, self._target)
        if not self._client.services_are_ready():
            return
        self._pending = True
        self._client.list_parameters().add_done_callback(self._on_list)

    def _on_list(self, fut: Any) -> None:
        try:
            names = list(fut.result().result.names)
        except Exception as exc:  # noqa: BLE001 - node gone: try again on the next poll
            self._retry(f'list_parameters of {self._target}: {exc}')
            return
        self._client.get_parameters(names).add_done_callback(lambda f: self._on_get(names, f))

    def _on_get(self, names: list[str], fut: Any) -> None:
        from rclpy.parameter import parameter_value_to_python
        try:
            values = [parameter_value_to_python(v) for v in fut.result().values]
        except Exception as exc:  # noqa: BLE001
            self._retry(f'get_parameters of {self._target}: {exc}')
            return
        self.done = True
        self._pending = False
        self.on_params(self._target, {n: (list(v) if isinstance(v, (list, tuple)) else v)
                                      for n, v in zip(names, values)})

    def _retry(self, why: str) -> None:
        self._pending = False
        self.node.get_logger().warning(f'campaign metadata: {why}; retrying')

    def close(self) -> None:
        if self._client is not None:
            try:
                self._client.destroy()
            except Exception:  # noqa: BLE001 - node may be destroyed already
                pass
            self._client = None


# ---------------------------------------------------------------------------------------------------------
# reading it back
# ---------------------------------------------------------------------------------------------------------

def read_campaign(bag: str | os.PathLike) -> dict[str, str]:
    """custom_data of a bag directory's metadata.yaml; else (a bare .mcap, a torn bag) the last campaign record
    of its MCAP files; {} when there is none."""
    bag = Path(bag)
    if bag.is_file() and bag.name == 'metadata.yaml':
        bag = bag.parent
    meta = bag / 'metadata.yaml' if bag.is_dir() else None
    if meta is not None and meta.is_file():
        try:
            info = (yaml.safe_load(meta.read_text(encoding='utf-8')) or {}).get('rosbag2_bagfile_information', {})
            custom = info.get('custom_data') or {}
            if custom:
                return {str(k): as_text(v) for k, v in custom.items()}
        except (yaml.YAMLError, OSError, AttributeError):
            pass
    files = sorted(bag.glob('*.mcap')) if bag.is_dir() else [bag]
    found: dict[str, str] = {}
    for path in files:
        found.update(read_campaign_records(path))
    return found


def read_campaign_records(path: os.PathLike | str) -> dict[str, str]:
    """The last campaign Metadata record of one MCAP file (summary index, else a stream scan); {} if none."""
    from mcap.reader import make_reader
    from mcap.records import Metadata
    from mcap.stream_reader import StreamReader
    last: dict[str, str] = {}
    try:
        with open(path, 'rb') as f:
            for md in make_reader(f).iter_metadata():
                if md.name == RECORD:
                    last = dict(md.metadata)
        if last:
            return last
    except Exception:  # noqa: BLE001 - torn file: scan the stream below
        pass
    try:
        with open(path, 'rb') as f:
            for rec in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                if isinstance(rec, Metadata) and rec.name == RECORD:
                    last = dict(rec.metadata)
    except Exception:  # noqa: BLE001 - torn tail: keep what was read
        pass
    return last
