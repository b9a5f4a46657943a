"""The one node helper of the suite: parameters with descriptors from YAML defaults, and ``main()``.

Every node of the three packages declares its parameters as :class:`Param` specs (default, description, range,
read-only), takes its defaults from its ``<node>: ros__parameters:`` section in config/ (so the installed YAML is
the single source of truth) and lets ROS overrides (``-p``, ``--params-file``) win, as rclpy does. Parameters that
cannot change at runtime are read-only: rclpy refuses a change with a reason. :func:`run_node` is every node's
``main``: init -> spin -> shutdown, with SIGINT/SIGTERM handled and the node's exit code returned; ``--help``
prints the node's purpose and parameter table (name, default, range, read-only, description) and exits 0.
"""
from __future__ import annotations

import gc
import os
import signal
import sys
import types
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from .configio import ConfigError, load_yaml
from .names import DEFAULT_NAMESPACE  # noqa: F401 - every node's namespace unless __ns:= remaps it (names.py)


@dataclass(frozen=True)
class Param:
    """One node parameter: name (dotted for nested keys), default, description, optional range and choices."""

    name: str
    default: Any
    description: str
    range: tuple[float, float] | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = True            # False: the node applies changes at runtime (its callback validates them)
    text: bool = False                # free text: any YAML scalar is taken as its text (a note "42" stays "42")

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.description + (f" (one of {', '.join(self.choices)})"
                                                                  if self.choices else ""),
                                read_only=self.read_only, dynamic_typing=self.text)
        if self.range is not None:
            lo, hi = self.range
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            elif isinstance(self.default, float):
                d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        return d


def flatten(d: dict, prefix: str = "") -> dict:
    """{'a': {'b': 1}} -> {'a.b': 1} (ROS parameter names of nested YAML keys)."""
    out: dict = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def unflatten(flat: dict) -> dict:
    """The inverse of :func:`flatten`."""
    out: dict = {}
    for k, v in flat.items():
        cur = out
        parts = k.split(".")
        for p in parts[:-1]:
            cur = cur.setdefault(p, {})
        cur[parts[-1]] = v
    return out


def yaml_defaults(config: str, node_name: str) -> dict:
    """Flattened ``<node_name>: ros__parameters:`` of ``config`` ({} when the file has no such section)."""
    data, _ = load_yaml(config)
    section = (data or {}).get(node_name, {}) or {}
    return flatten(dict(section.get("ros__parameters", {}) or {}))


def _typed(value: Any, default: Any) -> Any:
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, (list, tuple)):
        return list(value) if value is not None else []
    return value


def declare_params(node: Node, params: Iterable[Param], yaml: dict | None = None) -> dict[str, Any]:
    """Declare every spec (YAML value as default when given) and return the effective values by name."""
    values: dict[str, Any] = {}
    yaml = yaml or {}
    params = list(params)
    unknown = sorted(set(yaml) - {p.name for p in params})
    if unknown:
        raise ConfigError(f"{node.get_name()}: unknown parameter(s) in its YAML section: {', '.join(unknown)}")
    for p in params:
        default = _typed(yaml.get(p.name, p.default), p.default)
        if isinstance(default, (list, tuple)) and not default:
            node.declare_parameter(p.name, Parameter.Type.DOUBLE_ARRAY, p.descriptor())
            prm = node.get_parameter_or(p.name, Parameter(p.name, value=[]))
            values[p.name] = [] if prm.type_ == Parameter.Type.NOT_SET else list(prm.value)
            continue
        if isinstance(default, (list, tuple)):
            default = [float(x) for x in default] if all(isinstance(x, (int, float)) for x in default) else default
        if p.text:
            value = node.declare_parameter(p.name, default, p.descriptor()).value
            values[p.name] = "" if value is None else str(value)
            continue
        try:
            value = node.declare_parameter(p.name, default, p.descriptor()).value
        except InvalidParameterTypeException as exc:     # e.g. -p rate:=100 for a double: name the expected type
            raise ConfigError(f"parameter {p.name}: expected a {type(default).__name__} like {default!r} "
                              f"({exc})") from None
        except InvalidParameterValueException as exc:    # outside the descriptor's range
            raise ConfigError(f"parameter {p.name}: expected a value in [{p.range[0]}, {p.range[1]}] "
                              f"({exc})" if p.range else f"parameter {p.name}: {exc}") from None
        if p.choices and value not in p.choices:
            raise ConfigError(f"parameter {p.name}: expected one of {list(p.choices)}, got {value!r}")
        if p.range is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
            lo, hi = p.range
            if not lo <= value <= hi:
                raise ConfigError(f"parameter {p.name}: expected a value in [{lo}, {hi}], got {value!r}")
        values[p.name] = list(value) if isinstance(value, (tuple, list)) or type(value).__name__ == "array" \
            else value
    return values


def reject_unless(node: Node, handlers: dict[str, Callable[[Any], str]]) -> None:
    """Runtime parameter changes: ``handlers[name](value)`` applies a change and returns '' or a refusal reason;
    a writable parameter without a handler is refused (a change that cannot take effect is never accepted)."""

    def on_set(params: Sequence[Parameter]) -> SetParametersResult:
        for prm in params:
            fn = handlers.get(prm.name)
            if fn is None:
                return SetParametersResult(successful=False, reason=f"{prm.name} is read at start only")
            reason = fn(prm.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def _range_text(p: Param) -> str:
    if p.choices:
        return " | ".join(p.choices)
    if p.range is not None:
        return f"[{p.range[0]:g}, {p.range[1]:g}]"
    return ""


def params_table(params: Sequence[Param]) -> list[tuple[str, str, str, str, str]]:
    """(name, default, range, read-only or 'runtime', description) per parameter (help text, docs)."""
    return [(p.name, repr(p.default), _range_text(p), "read-only" if p.read_only else "runtime", p.description)
            for p in params]


def _module_params(factory: Callable[[], Node]) -> list[Param]:
    """Every Param of the tuples visible in the factory's module (its own and the ones it imports)."""
    mod = sys.modules.get(getattr(factory, "__module__", ""), None)
    out: list[Param] = []
    for value in vars(mod).values() if isinstance(mod, types.ModuleType) else ():
        if isinstance(value, tuple) and value and all(isinstance(v, Param) for v in value):
            out += [v for v in value if v not in out]
    return out


def help_text(name: str, doc: str, params: Sequence[Param]) -> str:
    """``<exe> --help``: the first paragraph of the node's docstring and its parameter table."""
    first = (doc or "").strip().split("\n\n")[0].strip()
    rows = params_table(params)
    w = max([len(r[0]) for r in rows] + [4])
    lines = [f"usage: {name} [--help] [--ros-args -p name:=value ... | --params-file FILE | -r from:=to]", "",
             first, "", f"Node namespace: /{DEFAULT_NAMESPACE} (remap with --ros-args -r __ns:=/other); "
             "docs/ros_interfaces.md lists its topics, services and frames.", ""]
    if rows:
        lines.append("parameters (name, default, range, when it can change, meaning):")
        lines += [f"  {r[0]:<{w}}  {r[1]:<14} {r[2]:<18} {r[3]:<9} {r[4]}" for r in rows]
    return "\n".join(lines)


def own_arguments(argv: Sequence[str]) -> list[str]:
    """The arguments before ``--ros-args`` (rclpy takes the rest), without the program name."""
    argv = list(argv[1:])
    return argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv


def freeze_startup_objects() -> None:
    """Put every object alive after start-up (rclpy, numpy, numba's compiled kernels, the robot model, the node)
    out of the cyclic garbage collector's reach (``gc.freeze``). A full collection walked them all: 61-199 ms in
    the controller adapter, longer than its setpoint stall timeout (docs/controller.md, "Garbage collection").
    The short-lived messages of the spin are collected as before."""
    gc.collect()
    gc.freeze()


#: parameter of the nodes on the setpoint path (controller adapter, sea_state, sea_model): the nice value of their
#: process (docs/controller.md, "Process priority")
PROCESS_NICE = "process_nice"
PROCESS_NICE_PARAM_DOC = ("nice value of the whole process (every thread): negative runs the setpoint path ahead of "
                          "observers such as the recorder; needs CAP_SYS_NICE, else a warning and no change")


def set_process_nice(nice: int, warn: Callable[[str], Any], info: Callable[[str], Any]) -> bool:
    """Give every thread of this process the nice value ``nice`` (Linux keeps one per thread, and the middleware's
    threads exist by now). Not permitted (no CAP_SYS_NICE, RLIMIT_NICE): ``warn`` once and keep the priority.
    Returns whether it was applied."""
    nice = int(nice)
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:                          # not Linux: the calling thread is the process
        tids = [0]
    for tid in tids:
        try:
            os.setpriority(os.PRIO_PROCESS, tid, nice)
        except ProcessLookupError:           # this thread ended meanwhile: the others still get it
            continue
        except PermissionError as exc:
            warn(f"{PROCESS_NICE} {nice} not applied ({exc.strerror}; it needs CAP_SYS_NICE or an RLIMIT_NICE): "
                 "normal priority, so a busy machine can delay the setpoint path")
            return False
    info(f"{PROCESS_NICE} {nice}: {len(tids)} threads")
    return True


def _apply_process_nice(node: Node) -> None:
    if node.has_parameter(PROCESS_NICE):
        nice = int(node.get_parameter(PROCESS_NICE).value)
        if nice != os.getpriority(os.PRIO_PROCESS, 0):
            log = node.get_logger()
            set_process_nice(nice, log.warning, log.info)


def run_node(factory: Callable[[], Node], args: list[str] | None = None, name: str = "",
             executor_factory: Callable[[], Any] = SingleThreadedExecutor,
             params: Sequence[Param] | None = None, errors: tuple[type[BaseException], ...] = (),
             usage: Callable[[], str] | None = None, ros_args_hint: str = "") -> int:
    """The one ``main()`` of every node: init -> construct -> spin -> shutdown.

    A node that declares ``process_nice`` gets that nice value for its whole process (:func:`set_process_nice`).
    The objects of the constructed node are frozen out of the garbage collector (:func:`freeze_startup_objects`)
    before the spin. SIGINT/SIGTERM end the spin; ``node.shutdown()`` (if defined) runs before the node is
    destroyed, also after an error. Returns ``node.exit_code`` (when set), the code of a ``SystemExit`` raised in a
    callback, or 0. A ConfigError (or one of ``errors``) while constructing or spinning exits 2 with its one-line
    message, never a traceback. ``--help`` prints ``usage()`` or :func:`help_text` (``params``, default: every
    Param tuple of the factory's module) and exits 0; any other argument before ``--ros-args`` is refused (exit 2);
    a bad ``--ros-args`` value exits 2 with ``ros_args_hint``."""
    argv = sys.argv if args is None else [name or "node", *args]
    own = own_arguments(argv)
    prog = name or "node"
    if any(a in ("-h", "--help") for a in own):
        if usage is not None:
            print(usage())
        else:
            doc = sys.modules[factory.__module__].__doc__ if factory.__module__ in sys.modules else factory.__doc__
            print(help_text(prog, doc or factory.__doc__ or "", _module_params(factory) if params is None else params))
        return 0
    if own:
        print(f"{prog}: unexpected argument {own[0]!r}: parameters go after --ros-args (-p name:=value); "
              f"see {prog} --help", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=argv)
    except RuntimeError as exc:          # rcl's argument parser: e.g. a -p value that is not YAML
        print(f"{prog}: bad --ros-args ({str(exc).split(', at ')[0]}){'; ' + ros_args_hint if ros_args_hint else ''}",
              file=sys.stderr)
        return 2
    node = None
    code = 0
    try:
        node = factory()
        _apply_process_nice(node)
        executor = executor_factory()
        executor.add_node(node)
        freeze_startup_objects()
        signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            executor.shutdown(timeout_sec=1.0)
    except SystemExit as exc:
        code = int(exc.code or 0)
    except (ConfigError, *errors) as exc:
        print(f"{prog}: {'configuration error: ' if isinstance(exc, ConfigError) else ''}{exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            try:
                shutdown = getattr(node, "shutdown", None)
                if callable(shutdown):
                    shutdown()
            finally:
                code = int(getattr(node, "exit_code", None) or code)
                node.destroy_node()
        rclpy.try_shutdown()
    return code
