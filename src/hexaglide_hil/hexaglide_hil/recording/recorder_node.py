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

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from hexaglide_kinematics.ros_node import Param, declare_params, run_node
from rclpy.node import Node

from . import campaign
from .bagio import BagError, BagWriter, BagWriterOptions
from .recorder import Recorder, RecorderOptions

#: read once at start-up; text parameters take any YAML scalar as text (a note "42" stays "42")
PARAMS = (
    Param('bag_dir', '', 'parent directory of the bag ("" = $HEXAGLIDE_BAG_DIR or ./bags)', text=True),
    Param('session', '', 'bag directory name ("" = hil_<UTC time>)', text=True),
    Param('include', [''], 'regexes (re.search) of topics to record; empty = every topic'),
    Param('exclude', [''], 'regexes of topics not to record'),
    Param('include_hidden', False, 'also record hidden topics (a name component starting with _)'),
    Param('qos_depth', 1000, 'keep_last depth of the recording subscriptions', range=(1, 100000)),
    Param('discovery_period', 1.0, 's between graph discovery passes (0.1 s during the first 5 s)',
          range=(0.01, 60.0)),
    Param('flush_period', 0.5, 's: a chunk is written at least this often (a SIGKILL loses at most that)',
          range=(0.001, 1.0)),
    Param('chunk_size', 1024 * 1024, 'bytes of uncompressed chunk before it is written', range=(1024, 1 << 30)),
    Param('compression', 'zstd', 'MCAP chunk compression', choices=('zstd', 'lz4', 'none')),
    Param('max_bag_size', 0, 'bytes per file before a split (0 = no split)', range=(0, 1 << 62)),
    Param('max_bag_duration', 0.0, 's per file before a split (0 = no split)', range=(0.0, 1e9)),
    Param('fsync', False, 'fsync after every flush'),
    Param('diagnostics_period', 1.0, 's between "recorder: bag" statuses on /diagnostics (0 = off)',
          range=(0.0, 3600.0)),
    Param('poll_period', 0.002, 's between drain passes of the subscriptions (0 = executor callbacks)',
          range=(0.0, 1.0)),
    Param('note', '', "campaign: the operator's free-text note (custom_data 'note')", text=True),
    Param('campaign_metadata', '', 'campaign: JSON/YAML mapping of further key/values for custom_data', text=True),
    Param('git_revision', '', 'campaign: git revision ("" = git describe --always --dirty of the checkout)',
          text=True),
    Param('robot_config', '', 'campaign: robot config whose hash is stored ("" = hexaglide.yaml as load_robot '
          'finds it)', text=True),
    Param('sea_state', '', 'campaign: JSON/YAML sea-state spec ("" = the parameters of the running sea-state node)',
          text=True),
    Param('sea_state_nodes', list(campaign.SEA_NODES), 'campaign: node names whose parameters are the sea-state '
          'spec'),
)


class RecorderNode(Node):
    """Thin adapter: parameters -> BagWriter + Recorder, timers for discovery, flushing and diagnostics."""

    def __init__(self) -> None:
        super().__init__('recorder')
        v = declare_params(self, PARAMS)
        bag_dir = v['bag_dir'] or os.environ.get('HEXAGLIDE_BAG_DIR', 'bags')
        session = v['session'] or time.strftime('hil_%Y%m%d_%H%M%S', time.gmtime())
        flush_period = float(v['flush_period'])
        discovery_period = float(v['discovery_period'])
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

    def shutdown(self) -> None:
        """Close the bag (run by :func:`run_node` at exit, also on SIGINT/SIGTERM)."""
        self.sea_probe.close()
        self.recorder.close()
        # the context may already be shut down (SIGINT/SIGTERM): plain stderr, not rosout
        print(f'recorder: bag closed: {self.bag_path} ({self.writer.message_count} messages)', file=sys.stderr)


def main(args: list[str] | None = None) -> int:
    # (rclpy 7.1's experimental EventsExecutor hangs with raw two-argument subscriptions: not used)
    return run_node(RecorderNode, args, 'recorder', params=PARAMS, errors=(ValueError, BagError, OSError),
                    ros_args_hint='quote text values: -p note:=\'"a: b"\'')


if __name__ == '__main__':
    sys.exit(main())
