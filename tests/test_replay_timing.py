"""Multi-process: the installed `replay` republishes bags with their timing (rate 1 and 2), topic selection,
remapping, start offset, loop and re-drive, also for bags written by rosbags' Writer and by small-mcap with the
mcap-ros2-support-fast encoder (no QoS, no metadata.yaml). Timing is checked on differences of receive times
against differences of logTime / rate, with a generous tolerance (the machine is shared)."""
import threading
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from sensor_msgs.msg import JointState

from hexaglide_hil.recording import bagio
from hexaglide_hil.recording.bagio import INFINITE, BagWriter
from rosproc import RosTestNode

pytestmark = pytest.mark.ros

SP, MEAS, STATE = '/hexaglide/setpoint/pose', '/hexaglide/platform/pose', '/hexaglide/sliders/state'
T0 = 1_700_000_000_000_000_000
N = 120


def _intervals():
    """Irregular logTime steps [ns]: 5 ms / 15 ms alternating and one 250 ms gap (1.45 s in all)."""
    d = np.where(np.arange(N) % 2 == 0, 5_000_000, 15_000_000)
    d[60] = 250_000_000
    d[0] = 0
    return np.cumsum(d)


def _pose(i, t_ns):
    m = PoseStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
    m.header.frame_id = 'hexaglide_base'
    m.pose.position.x = float(i)
    m.pose.orientation.w = 1.0
    return m


def _qos(rel=QosReliability.RELIABLE):
    return Qos(QosHistory.KEEP_LAST, 10, rel, QosDurability.VOLATILE, INFINITE, INFINITE, QosLiveliness.AUTOMATIC,
               INFINITE, False)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('replay_bags')
    offs = _intervals()
    # 1) our recorder's writer
    w = BagWriter(root / 'own')
    tsp = w.add_topic(SP, 'geometry_msgs/msg/PoseStamped', [_qos()])
    tme = w.add_topic(MEAS, 'geometry_msgs/msg/PoseStamped', [_qos(QosReliability.BEST_EFFORT)])
    tst = w.add_topic(STATE, 'sensor_msgs/msg/JointState', [_qos()])
    for i, o in enumerate(offs):
        t = T0 + int(o)
        w.write(tsp, serialize_message(_pose(i, t)), t, t)
        w.write(tme, serialize_message(_pose(1000 + i, t)), t + 100_000, t)
        w.write(tst, serialize_message(JointState(name=['slider_1'], position=[float(i)])), t + 200_000, t)
    w.close()
    # 2) rosbags' own rosbag2 writer (MCAP, version 9)
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    with Writer(root / 'rosbags', version=9, storage_plugin=StoragePlugin.MCAP) as rw:
        conn = rw.add_connection(SP, 'geometry_msgs/msg/PoseStamped', typestore=ts, offered_qos_profiles=[_qos()])
        for i, o in enumerate(offs):
            rw.write(conn, T0 + int(o), serialize_message(_pose(i, T0 + int(o))))
    # 3) a bare .mcap from small-mcap + the mcap-ros2-support-fast encoder: no QoS, no rosbag2 record
    from mcap_ros2_support_fast.writer import ROS2EncoderFactory
    from small_mcap import McapWriter
    with open(root / 'foreign.mcap', 'wb') as f:
        mw = McapWriter(f, encoder_factory=ROS2EncoderFactory())
        mw.start(profile='ros2')
        mw.add_schema(1, 'geometry_msgs/msg/PoseStamped', 'ros2msg',
                      bagio.type_info('geometry_msgs/msg/PoseStamped')[0].encode())
        mw.add_channel(1, SP, 'cdr', 1)
        for i, o in enumerate(offs):
            t = T0 + int(o)
            sec, nsec = divmod(t, 1_000_000_000)
            mw.add_message_encode(1, t, {
                'header': {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': 'hexaglide_base'},
                'pose': {'position': {'x': float(i), 'y': 0.0, 'z': 0.0},
                         'orientation': {'x': 0.0, 'y': 0.0, 'z': 0.0, 'w': 1.0}}}, t)
        mw.finish()
    return {'own': root / 'own', 'rosbags': root / 'rosbags', 'foreign': root / 'foreign.mcap', 'offs': offs}


class Arrivals:
    """Subscriptions on a RosTestNode recording (source timestamp [s] set by the replaying publisher's middleware,
    message), so the test's own executor delays do not enter the timing check."""

    def __init__(self, rt, topics, msg_type=PoseStamped, best_effort=()):
        self.lock = threading.Lock()
        self.got = {t: [] for t in topics}
        be = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.subs = [rt.node.create_subscription(msg_type, t, self._cb(t), be if t in best_effort else 1000)
                     for t in topics]

    def _cb(self, topic):
        def cb(msg, info):
            with self.lock:
                self.got[topic].append((info['source_timestamp'] / 1e9, msg))
        return cb

    def wait(self, topic, n, timeout=60.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if len(self.got[topic]) >= n:
                    return list(self.got[topic])
            time.sleep(0.02)
        raise TimeoutError(f'{topic}: {len(self.got[topic])} of {n} messages')


def _replay(proc_manager, bag, *args):
    return proc_manager.start('hexaglide_hil', 'replay',
                              args=[str(bag), '--wait-subscribers', '30', '--delay', '0.5', *map(str, args)])


@pytest.mark.parametrize('rate', [1.0, 2.0])
def test_replay_timing_error_bounded(proc_manager, bags, rate):
    with RosTestNode() as rt:
        arr = Arrivals(rt, [SP])
        p = _replay(proc_manager, bags['own'], '--include', f'^{SP}$', '--rate', rate)
        got = arr.wait(SP, N)
        assert p.wait(60) == 0, p.log_tail()
    assert [int(m.pose.position.x) for _, m in got] == list(range(N))        # count, order, content
    recv = np.array([t for t, _ in got])
    expect = bags['offs'] / 1e9 / rate
    err = (recv - recv[0]) - expect
    err -= np.median(err)
    # generous bounds on a shared 2-core machine: typical error is well below 1 ms
    assert np.percentile(np.abs(err), 90) < 0.030, np.percentile(np.abs(err), [50, 90, 100])
    assert np.abs(err).max() < 0.250, np.abs(err).max()
    span = recv[-1] - recv[0]
    assert span == pytest.approx(expect[-1], rel=0.15)
    assert 'lateness p50' in p.log_text()


def test_replay_select_remap_offset(proc_manager, bags):
    """--exclude sliders, --remap the measured pose, --start-offset 0.5 s."""
    offs = bags['offs']
    n_after = int((offs >= 500_000_000).sum())
    with RosTestNode() as rt:
        # the measured pose was recorded from a best-effort publisher: replayed best-effort (recorded QoS)
        arr = Arrivals(rt, [SP, MEAS, '/replayed/pose'], best_effort=('/replayed/pose', MEAS))
        js = rt.subscribe_collect(STATE, JointState, 1000)
        p = _replay(proc_manager, bags['own'], '--exclude', '^/hexaglide/sliders/', '--remap',
                    f'{MEAS}:=/replayed/pose', '--start-offset', 0.5, '--rate', 4)
        got = arr.wait('/replayed/pose', n_after)
        arr.wait(SP, n_after)
        assert p.wait(60) == 0, p.log_tail()
        time.sleep(0.3)
        assert not arr.got[MEAS] and not js
    assert [int(m.pose.position.x) for _, m in got] == [1000 + i for i in range(N) if offs[i] >= 500_000_000]


@pytest.mark.parametrize('which', ['rosbags', 'foreign'])
def test_replay_bags_of_other_writers(proc_manager, bags, which):
    with RosTestNode() as rt:
        arr = Arrivals(rt, [SP])
        p = _replay(proc_manager, bags[which], '--rate', 4)
        got = arr.wait(SP, N)
        assert p.wait(60) == 0, p.log_tail()
    assert [int(m.pose.position.x) for _, m in got] == list(range(N))
    assert got[5][1].header.stamp.sec == (T0 + int(bags['offs'][5])) // 1_000_000_000   # not re-stamped


def test_replay_redrive_plays_only_setpoints_restamped(proc_manager, bags):
    with RosTestNode() as rt:
        arr = Arrivals(rt, [SP, MEAS])
        js = rt.subscribe_collect(STATE, JointState, 1000)
        p = _replay(proc_manager, bags['own'], '--redrive', '--rate', 4)
        got = arr.wait(SP, N)
        assert p.wait(60) == 0, p.log_tail()
        assert not arr.got[MEAS] and not js
    now = time.time()
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in got])
    assert np.all(np.abs(stamps - now) < 60.0)              # re-stamped to the replay time, not 2023
    assert np.all(np.diff(stamps) > 0)
    assert [int(m.pose.position.x) for _, m in got] == list(range(N))


def test_replay_loop(proc_manager, bags):
    with RosTestNode() as rt:
        arr = Arrivals(rt, [SP])
        p = _replay(proc_manager, bags['own'], '--include', f'^{SP}$', '--loop', '--max-loops', 2, '--rate', 8)
        got = arr.wait(SP, 2 * N)
        assert p.wait(60) == 0, p.log_tail()
    assert [int(m.pose.position.x) for _, m in got] == list(range(N)) * 2


def test_replay_refuses_torn_bag_and_unknown_topics(proc_manager, bags, tmp_path):
    torn = tmp_path / 'torn'
    torn.mkdir()
    (torn / 'torn_0.mcap').write_bytes((bags['own'] / 'own_0.mcap').read_bytes()[:5000])
    p = proc_manager.start('hexaglide_hil', 'replay', args=[str(torn)])
    assert p.wait(60) == 1 and 'reindex' in p.log_text()
    p = proc_manager.start('hexaglide_hil', 'replay', args=[str(bags['own']), '--include', '^/nothing'])
    assert p.wait(60) == 1 and 'no topic matches' in p.log_text()
