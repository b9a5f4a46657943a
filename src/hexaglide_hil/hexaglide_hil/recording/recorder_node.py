"""`recorder` node: records every topic of the session into bags/<session>/ (rosbag2 Jazzy MCAP bag).

Parameters (ros__parameters): bag_dir (default $HEXAGLIDE_BAG_DIR or ./bags), session (default
hil_<UTC time>), include / exclude (regex lists), include_hidden, qos_depth, discovery_period [s],
flush_period [s] (<= 1 s: a SIGKILL loses at most that), chunk_size [B], compression (zstd|lz4|none),
max_bag_size [B] and max_bag_duration [s] (0 = no split), fsync, diagnostics_period [s],
poll_period [s] (drain-thread period; 0 = executor callbacks).
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from .bagio import BagWriter, BagWriterOptions
from .recorder import Recorder, RecorderOptions


class RecorderNode(Node):
    """Thin adapter: parameters -> BagWriter + Recorder, timers for discovery, flushing and diagnostics."""

    def __init__(self) -> None:
        super().__init__('recorder')
        p = self.declare_parameter
        bag_dir = p('bag_dir', os.environ.get('HEXAGLIDE_BAG_DIR', 'bags')).value
        session = p('session', '').value or time.strftime('hil_%Y%m%d_%H%M%S', time.gmtime())
        include = [s for s in p('include', ['']).value if s]
        exclude = [s for s in p('exclude', ['']).value if s]
        flush_period = float(p('flush_period', 0.5).value)
        if not 0.0 < flush_period <= 1.0:
            raise ValueError(f'recorder.flush_period: expected 0 < value <= 1.0 s, got {flush_period}')
        discovery_period = float(p('discovery_period', 1.0).value)
        if discovery_period <= 0.0:
            raise ValueError(f'recorder.discovery_period: expected > 0 s, got {discovery_period}')
        opts = BagWriterOptions(
            chunk_size=int(p('chunk_size', 1024 * 1024).value),
            compression=str(p('compression', 'zstd').value),
            flush_period=flush_period,
            max_bag_size=int(p('max_bag_size', 0).value),
            max_bag_duration=float(p('max_bag_duration', 0.0).value),
            fsync=bool(p('fsync', False).value),
            custom_data={'recorder': 'hexaglide_hil/recorder', 'session': session})
        self.bag_path = Path(bag_dir) / session
        self.writer = BagWriter(self.bag_path, opts)
        self.recorder = Recorder(self, self.writer, RecorderOptions(
            include=tuple(include), exclude=tuple(exclude),
            include_hidden=bool(p('include_hidden', False).value),
            qos_depth=int(p('qos_depth', 1000).value), discovery_period=discovery_period,
            poll_period=float(p('poll_period', 0.002).value)))
        self.get_logger().info(f'recording to {self.bag_path.resolve()}')
        # discover fast while the DDS graph settles (first 5 s), then every discovery_period
        self._t_start = time.monotonic()
        self._t_disc = -1e9
        self._disc_period = discovery_period
        self.recorder.discover()
        self.create_timer(min(0.1, discovery_period), self._discover_tick)
        self.create_timer(flush_period / 2.0, lambda: self.writer.flush(if_older_than=flush_period))
        diag_period = float(p('diagnostics_period', 1.0).value)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        if diag_period > 0:
            self.create_timer(diag_period, self._publish_diagnostics)

    def _discover_tick(self) -> None:
        now = time.monotonic()
        period = min(0.1, self._disc_period) if now - self._t_start < 5.0 else self._disc_period
        if now - self._t_disc >= period:
            self._t_disc = now
            self.recorder.discover()

    def _publish_diagnostics(self) -> None:
        w = self.writer
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name='hexaglide/recorder',
                              hardware_id='recorder', message=f'recording {len(self.recorder.topics)} topics')
        st.values = [KeyValue(key='bag', value=str(self.bag_path)),
                     KeyValue(key='topics', value=str(len(self.recorder.topics))),
                     KeyValue(key='messages', value=str(w.message_count)),
                     KeyValue(key='file', value=w.files[-1].path)]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)

    def close(self) -> None:
        self.recorder.close()
        # the context may already be shut down (SIGINT/SIGTERM): plain stderr, not rosout
        print(f'recorder: bag closed: {self.bag_path} ({self.writer.message_count} messages)', file=sys.stderr)


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = RecorderNode()
        # (rclpy 7.1's experimental EventsExecutor hangs with raw two-argument subscriptions: not used)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as exc:
        print(f'recorder: {exc}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
