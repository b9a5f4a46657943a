"""`recorder` node: records every topic of the session into bags/<session>/ (rosbag2 Jazzy MCAP bag), with the
session's campaign metadata (operator note, git revision, robot config hash, sea-state spec and seed).

    recorder [--help] [--ros-args -p name:=value ...]

Parameters: :data:`PARAMS` (``recorder --help`` prints them). All are read once at start-up (read-only).
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from . import campaign
from .bagio import BagError, BagWriter, BagWriterOptions
from .recorder import Recorder, RecorderOptions

#: name -> (default, description); text parameters accept any YAML scalar (a note "42" stays text)
PARAMS: dict[str, tuple[Any, str]] = {
    'bag_dir': ('', 'parent directory of the bag ("" = $HEXAGLIDE_BAG_DIR or ./bags)'),
    'session': ('', 'bag directory name ("" = hil_<UTC time>)'),
    'include': ([''], 'regexes (re.search) of topics to record; empty = every topic'),
    'exclude': ([''], 'regexes of topics not to record'),
    'include_hidden': (False, 'also record hidden topics (a name component starting with _)'),
    'qos_depth': (1000, 'keep_last depth of the recording subscriptions'),
    'discovery_period': (1.0, 's between graph discovery passes (0.1 s during the first 5 s)'),
    'flush_period': (0.5, 's, 0 < value <= 1: a chunk is written at least this often (a SIGKILL loses at most that)'),
    'chunk_size': (1024 * 1024, 'bytes of uncompressed chunk before it is written'),
    'compression': ('zstd', 'MCAP chunk compression: zstd | lz4 | none'),
    'max_bag_size': (0, 'bytes per file before a split (0 = no split)'),
    'max_bag_duration': (0.0, 's per file before a split (0 = no split)'),
    'fsync': (False, 'fsync after every flush'),
    'diagnostics_period': (1.0, 's between "recorder: bag" statuses on /diagnostics (0 = off)'),
    'poll_period': (0.002, 's between drain passes of the subscriptions (0 = executor callbacks)'),
    'note': ('', "campaign: the operator's free-text note (custom_data 'note')"),
    'campaign_metadata': ('', 'campaign: JSON/YAML mapping of further key/values for custom_data'),
    'git_revision': ('', 'campaign: git revision ("" = git describe --always --dirty of the checkout)'),
    'robot_config': ('', 'campaign: robot config whose hash is stored ("" = hexaglide.yaml as load_robot finds it)'),
    'sea_state': ('', 'campaign: JSON/YAML sea-state spec ("" = the parameters of the running sea-state node)'),
    'sea_state_nodes': (list(campaign.SEA_NODES), 'campaign: node names whose parameters are the sea-state spec'),
}
TEXT_PARAMS = ('session', 'bag_dir', 'note', 'campaign_metadata', 'git_revision', 'robot_config', 'sea_state')


def help_text() -> str:
    rows = [f'  {name:<20} {default!r:<22} {text}' for name, (default, text) in PARAMS.items()]
    return ('usage: recorder [--help] [--ros-args -p name:=value ...]\n\n'
            'Records every topic of the ROS graph into <bag_dir>/<session>/ (rosbag2 Jazzy bag, MCAP storage) with\n'
            'the campaign metadata in metadata.yaml custom_data and the MCAP metadata. SIGINT/SIGTERM close the\n'
            'bag; after a SIGKILL run `reindex <bag>`.\n\nparameters (name, default, meaning):\n' + '\n'.join(rows))


class RecorderNode(Node):
    """Thin adapter: parameters -> BagWriter + Recorder, timers for discovery, flushing and diagnostics."""

    def __init__(self) -> None:
        super().__init__('recorder')
        v = self._declare_all()
        bag_dir = v['bag_dir'] or os.environ.get('HEXAGLIDE_BAG_DIR', 'bags')
        session = v['session'] or time.strftime('hil_%Y%m%d_%H%M%S', time.gmtime())
        flush_period = float(v['flush_period'])
        if not 0.0 < flush_period <= 1.0:
            raise ValueError(f'recorder.flush_period: expected 0 < value <= 1.0 s, got {flush_period}')
        discovery_period = float(v['discovery_period'])
        if discovery_period <= 0.0:
            raise ValueError(f'recorder.discovery_period: expected > 0 s, got {discovery_period}')
        custom = {'recorder': 'hexaglide_hil/recorder', 'session': session}
        custom.update(campaign.build(note=v['note'], campaign_metadata=v['campaign_metadata'],
                                     git_rev=v['git_revision'], robot_config=v['robot_config'],
                                     sea_state=v['sea_state']))
        opts = BagWriterOptions(
            chunk_size=int(v['chunk_size']), compression=str(v['compression']), flush_period=flush_period,
            max_bag_size=int(v['max_bag_size']), max_bag_duration=float(v['max_bag_duration']),
            fsync=bool(v['fsync']), custom_data=custom)
        self.bag_path = Path(bag_dir) / session
        self.writer = BagWriter(self.bag_path, opts)
        self.recorder = Recorder(self, self.writer, RecorderOptions(
            include=tuple(s for s in v['include'] if s), exclude=tuple(s for s in v['exclude'] if s),
            include_hidden=bool(v['include_hidden']), qos_depth=int(v['qos_depth']),
            discovery_period=discovery_period, poll_period=float(v['poll_period'])))
        self.get_logger().info(f'recording to {self.bag_path.resolve()}')
        self.get_logger().info(
            f"campaign: git {custom['git_revision']}, robot config {custom['robot_config_hash'][:23]}, "
            f"sea state {custom.get('sea_state_origin', 'from the sea-state node when it appears')}, "
            f"note {custom['note']!r}")
        self.sea_probe = campaign.SeaStateProbe(
            self, [] if custom.get('sea_state') else [s for s in v['sea_state_nodes'] if s], self._on_sea_params)
        # discover fast while the DDS graph settles (first 5 s), then every discovery_period
        self._t_start = time.monotonic()
        self._t_disc = -1e9
        self._disc_period = discovery_period
        self.recorder.discover()
        self.create_timer(min(0.1, discovery_period), self._discover_tick)
        self.create_timer(flush_period / 2.0, lambda: self.writer.flush(if_older_than=flush_period))
        diag_period = float(v['diagnostics_period'])
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        if diag_period > 0:
            self.create_timer(diag_period, self._publish_diagnostics)

    def _declare_all(self) -> dict[str, Any]:
        out = {}
        for name, (default, text) in PARAMS.items():
            desc = ParameterDescriptor(description=text, read_only=True, dynamic_typing=name in TEXT_PARAMS)
            value = self.declare_parameter(name, default, desc).value
            out[name] = ('' if value is None else str(value)) if name in TEXT_PARAMS else value
        return out

    def _discover_tick(self) -> None:
        now = time.monotonic()
        period = min(0.1, self._disc_period) if now - self._t_start < 5.0 else self._disc_period
        if now - self._t_disc >= period:
            self._t_disc = now
            self.recorder.discover()
            self.sea_probe.poll()

    def _on_sea_params(self, node_name: str, params: dict[str, Any]) -> None:
        if self.recorder.closed:
            return
        updated = campaign.with_sea_state(self.writer.options.custom_data, node_name, params)
        self.writer.update_custom_data(updated)
        self.get_logger().info(f"campaign: sea state from {node_name} (seed {updated.get('sea_state_seed') or '-'})")

    def _publish_diagnostics(self) -> None:
        w = self.writer
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name='recorder: bag',
                              hardware_id='recorder', message=f'recording {len(self.recorder.topics)} topics')
        st.values = [KeyValue(key='bag', value=str(self.bag_path)),
                     KeyValue(key='topics', value=str(len(self.recorder.topics))),
                     KeyValue(key='messages', value=str(w.message_count)),
                     KeyValue(key='file', value=w.files[-1].path)]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)

    def close(self) -> None:
        self.sea_probe.close()
        self.recorder.close()
        # the context may already be shut down (SIGINT/SIGTERM): plain stderr, not rosout
        print(f'recorder: bag closed: {self.bag_path} ({self.writer.message_count} messages)', file=sys.stderr)


def _own_args(argv: list[str]) -> list[str]:
    """Arguments before --ros-args (rclpy takes the rest)."""
    return argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else ['recorder', *args]
    own = _own_args(argv)
    if any(a in ('-h', '--help') for a in own):
        print(help_text())
        return 0
    if own:
        print(f'recorder: unexpected argument {own[0]!r}: parameters go after --ros-args '
              f'(-p name:=value); see recorder --help', file=sys.stderr)
        return 2
    try:
        rclpy.init(args=argv)
    except RuntimeError as exc:          # rclpy's RCLError: a -p value that is not YAML
        text = str(exc).split(', at ')[0]
        print(f'recorder: bad --ros-args ({text}); quote text values: -p note:=\'"a: b"\'', file=sys.stderr)
        return 2
    node = None
    rc = 0
    try:
        node = RecorderNode()
        # (rclpy 7.1's experimental EventsExecutor hangs with raw two-argument subscriptions: not used)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, BagError, OSError) as exc:     # bad parameters, bag path not writable or not empty
        print(f'recorder: {exc}', file=sys.stderr)
        rc = 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return rc

if __name__ == '__main__':
    sys.exit(main())
