"""Recorder engine in-process on a private domain: topic selection, QoS adaptation as rosbag2 does it
(transient-local caught, best-effort publisher joining later -> re-subscribed best-effort), hidden topics."""
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from hexaglide_hil.recording import bag_check
from hexaglide_hil.recording.bagio import BagWriter
from hexaglide_hil.recording.recorder import Recorder, RecorderOptions
from rosproc import ros_context, ros_env_fixture  # noqa: F401  (fixture)

pytestmark = pytest.mark.ros


@pytest.fixture
def ctx(ros_env):
    with ros_context() as context:
        yield context


def _spin_until(ex, pred, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.02)
        if pred():
            return True
    return False


def test_bag_recorder_qos_adaptation_and_selection(ctx, tmp_path):
    pub_node = rclpy.create_node('graph_pub', context=ctx)
    rec_node = rclpy.create_node('graph_rec', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(pub_node)
    ex.add_node(rec_node)
    latched = pub_node.create_publisher(String, '/hexaglide/test/latched',
                                        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    latched.publish(String(data='before the recorder'))
    rel = pub_node.create_publisher(String, '/hexaglide/test/mixed', 10)
    pub_node.create_publisher(String, '/hexaglide/test/excluded', 10)
    pub_node.create_publisher(String, '/hexaglide/_hidden/x', 10)
    writer = BagWriter(tmp_path / 'graph')
    rec = Recorder(rec_node, writer, RecorderOptions(include=('^/hexaglide/test/', '^/hexaglide/_hidden/'),
                                                     exclude=('excluded$',), qos_depth=50))
    try:
        assert _spin_until(ex, lambda: rec.discover() >= 0 and len(rec.topics) == 2), rec.topics
        assert rec.topics == ['/hexaglide/test/latched', '/hexaglide/test/mixed']     # hidden + excluded not
        assert rec._requested['/hexaglide/test/latched'].durability.name == 'TRANSIENT_LOCAL'
        assert rec._requested['/hexaglide/test/mixed'].reliability.name == 'RELIABLE'
        assert _spin_until(ex, lambda: rel.get_subscription_count() > 0)
        rel.publish(String(data='reliable 1'))
        # a best-effort publisher joins the topic: the recorder must re-subscribe best-effort to hear both
        be = pub_node.create_publisher(String, '/hexaglide/test/mixed',
                                       QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        assert _spin_until(ex, lambda: rec.discover() >= 0 and
                           rec._requested['/hexaglide/test/mixed'].reliability.name == 'BEST_EFFORT')
        assert _spin_until(ex, lambda: be.get_subscription_count() > 0 and rel.get_subscription_count() > 0)
        time.sleep(0.3)
        be.publish(String(data='best effort 2'))
        rel.publish(String(data='reliable 3'))
        assert _spin_until(ex, lambda: rec.received >= 3, timeout=10)
        time.sleep(0.3)
    finally:
        rec.close()
        ex.shutdown()
        pub_node.destroy_node()
        rec_node.destroy_node()
    got = [(m.topic, m.data) for m in bag_check.read_anyreader(tmp_path / 'graph')]
    from rclpy.serialization import deserialize_message
    texts = [(t, deserialize_message(d, String).data) for t, d in got]
    assert ('/hexaglide/test/latched', 'before the recorder') in texts
    mixed = [x for t, x in texts if t == '/hexaglide/test/mixed']
    assert 'best effort 2' in mixed and 'reliable 3' in mixed
