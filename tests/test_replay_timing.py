"""Multi-process: the installed `replay` republishes bags with their timing (rate 1 and 2), topic selection,
remapping, start offset, playback duration, loop, /clock, pause / step / resume through its services, QoS
overrides and re-drive (with its refusals), also for bags written by rosbags' Writer and by small-mcap with the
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

from hexaglide_hil.recording import bagio, campaign
from hexaglide_hil.recording.bagio import INFINITE, BagWriter, BagWriterOptions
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
    # 1) our recorder's writer, with campaign metadata of this robot config
    w = BagWriter(root / 'own', BagWriterOptions(custom_data=campaign.build(note='replay test', git_rev='test')))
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
    message), so the test's own executor delays do not enter the timing check. The source timestamp (wall clock) is
    moved onto the steady clock with the wall-to-steady offset read in the callback: this machine's wall clock is
    slewed (measured 0.5 %) and was seen to step by seconds, the steady clock is what replay schedules on."""

    def __init__(self, rt, topics, msg_type=PoseStamped, best_effort=()):
        self.lock = threading.Lock()
        self.got = {t: [] for t in topics}
        be = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.subs = [rt.node.create_subscription(msg_type, t, self._cb(t), be if t in best_effort else 1000)
                     for t in topics]

    def _cb(self, topic):
        def cb(msg, info):
            steady_minus_wall = time.monotonic() - time.time()
            with self.lock:
                self.got[topic].append((info['source_timestamp'] / 1e9 + steady_minus_wall, msg))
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
    """Only the setpoints, stamps moved to the replay time by ONE constant shift: the recorded spacing is kept to
    the nanosecond, whatever the lateness of single messages."""
    with RosTestNode() as rt:
        arr = Arrivals(rt, [SP, MEAS])
        js = rt.subscribe_collect(STATE, JointState, 1000)
        p = _replay(proc_manager, bags['own'], '--redrive')
        got = arr.wait(SP, N)
        assert p.wait(60) == 0, p.log_tail()
        assert not arr.got[MEAS] and not js
    assert 'robot config matches the bag' in p.log_text()
    now = time.time()
    ns = np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for _, m in got])
    assert np.all(np.abs(ns / 1e9 - now) < 60.0)              # re-stamped to the replay time, not 2023
    assert np.array_equal(np.diff(ns), np.diff(bags['offs']))  # recorded spacing kept exactly
    assert [int(m.pose.position.x) for _, m in got] == list(range(N))


def _write_setpoint_bag(path, custom_data=None, frame='hexaglide_base', n=20):
    w = BagWriter(path, BagWriterOptions(custom_data=custom_data or {}))
    t = w.add_topic(SP, 'geometry_msgs/msg/PoseStamped', [_qos()])
    for i in range(n):
        m = _pose(i, T0 + i * 10_000_000)
        m.header.frame_id = frame
        w.write(t, serialize_message(m), T0 + i * 10_000_000, T0 + i * 10_000_000)
    w.close()
    return path


@pytest.mark.parametrize('case', ['rate', 'clock', 'loop', 'no_hash', 'other_config', 'frame'])
def test_replay_redrive_refuses_unsafe_bags_and_options(proc_manager, bags, tmp_path, case):
    good = campaign.build(git_rev='test')
    bag, args, why = bags['own'], [], ''
    if case == 'rate':
        args, why = ['--rate', 2], 'needs --rate 1'
    elif case == 'clock':
        args, why = ['--clock'], 'wall clock'
    elif case == 'loop':
        args, why = ['--loop'], 'jump'
    elif case == 'no_hash':
        bag, why = bags['rosbags'], 'no robot config hash'
    elif case == 'other_config':
        bag = _write_setpoint_bag(tmp_path / 'other', {**good, 'robot_config_hash': 'sha256:' + '0' * 64})
        why = 'another robot config'
    else:
        bag, why = _write_setpoint_bag(tmp_path / 'frame', good, frame='world'), "frame 'world'"
    p = _replay(proc_manager, bag, '--redrive', *args)
    assert p.wait(60) == 1, p.log_tail()
    lines = [ln for ln in p.log_text().splitlines() if ln.startswith('replay:')]
    assert len(lines) == 1 and why in lines[0], p.log_text()
    assert 'Traceback' not in p.log_text()


def test_replay_redrive_unknown_config_allowed_explicitly(proc_manager, bags):
    with RosTestNode() as rt:
        arr = Arrivals(rt, [SP])
        p = _replay(proc_manager, bags['rosbags'], '--redrive', '--allow-unknown-config')
        arr.wait(SP, N)
        assert p.wait(60) == 0, p.log_tail()
    assert '--allow-unknown-config was given' in p.log_text()


class Clock:
    """/clock subscriber (best effort, like rclpy's time source): (receive order) bag-time values [ns]."""

    def __init__(self, rt):
        from rosgraph_msgs.msg import Clock as ClockMsg
        self.lock = threading.Lock()
        self.values = []
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.sub = rt.node.create_subscription(ClockMsg, '/clock', self._cb, qos)

    def _cb(self, msg):
        with self.lock:
            self.values.append((time.monotonic(), msg.clock.sec * 1_000_000_000 + msg.clock.nanosec))

    def snapshot(self):
        with self.lock:
            return list(self.values)


def test_replay_clock_follows_bag_time(proc_manager, bags):
    with RosTestNode() as rt:
        arr = Arrivals(rt, [SP])
        clk = Clock(rt)
        arr_mono = []
        arr.subs.append(rt.node.create_subscription(PoseStamped, SP, lambda m: arr_mono.append(
            (time.monotonic(), int(m.pose.position.x))), 1000))
        p = _replay(proc_manager, bags['own'], '--include', f'^{SP}$', '--clock', 50)
        arr.wait(SP, N)
        assert p.wait(60) == 0, p.log_tail()
        values = clk.snapshot()
    t_end = T0 + int(bags['offs'][-1])
    v = np.array([x for _, x in values])
    assert len(v) >= 10
    assert np.all(np.diff(v) >= 0)                              # bag time never runs backwards
    assert v[0] >= T0 and v[-1] <= t_end + 2_000_000_000
    assert np.any(v == T0)                                      # frozen at the start during --delay
    # the clock at each message's arrival is close to that message's log time (loose: shared machine)
    tm, vm = np.array([t for t, _ in values]), v
    errs = []
    for t_arr, i in arr_mono:
        k = np.searchsorted(tm, t_arr) - 1
        if 0 <= k < len(tm) - 1 and vm[k] > T0:
            clock_at = vm[k] + (t_arr - tm[k]) * 1e9            # rate 1: interpolate from the last tick
            errs.append((clock_at - (T0 + int(bags['offs'][i]))) / 1e9)
    assert len(errs) > N // 2
    err = np.abs(errs)
    assert np.percentile(err, 90) < 0.1 and err.max() < 0.5, np.percentile(err, [50, 90, 100])


def test_replay_start_paused_step_and_resume_through_services(proc_manager, bags):
    from std_srvs.srv import Trigger
    with RosTestNode() as rt:
        arr = Arrivals(rt, [SP])
        clk = Clock(rt)
        p = _replay(proc_manager, bags['own'], '--include', f'^{SP}$', '--start-paused', '--clock', 50)
        assert rt.call_service(Trigger, '/replay/is_paused').success
        time.sleep(1.5)                                          # paused: nothing is published, time stands
        assert not arr.got[SP]
        assert {x for _, x in clk.snapshot()} == {T0}
        for _ in range(3):
            r = rt.call_service(Trigger, '/replay/play_next')
            assert r.success, r.message
        got = arr.wait(SP, 3)
        time.sleep(0.3)
        assert [int(m.pose.position.x) for _, m in arr.got[SP]] == [0, 1, 2]
        t2 = T0 + int(bags['offs'][2])
        wait_clock = time.monotonic() + 10
        while clk.snapshot()[-1][1] != t2 and time.monotonic() < wait_clock:
            time.sleep(0.05)
        assert clk.snapshot()[-1][1] == t2                     # the clock jumped to the stepped message
        assert rt.call_service(Trigger, '/replay/toggle_paused').message == 'playing'
        assert not rt.call_service(Trigger, '/replay/play_next').success   # only while paused
        got = arr.wait(SP, N)
        assert p.wait(60) == 0, p.log_tail()
    assert [int(m.pose.position.x) for _, m in got] == list(range(N))
    assert '3 stepped' in p.log_text()


def test_replay_qos_override_file_and_exact_topics(proc_manager, bags, tmp_path):
    """--qos-profile-overrides-path (rosbag2 format) changes the offered QoS; --topics / --exclude-topics select
    exact names; --playback-duration ends the window."""
    over = tmp_path / 'qos.yaml'
    over.write_text(f'{SP}:\n  reliability: best_effort\n  durability: transient_local\n  depth: 7\n'
                    '  deadline: {sec: 2, nsec: 0}\n')
    offs = bags['offs']
    window = [i for i in range(N) if 500_000_000 <= offs[i] < 800_000_000]
    with RosTestNode() as rt:
        arr = Arrivals(rt, [SP, MEAS], best_effort=(SP, MEAS))
        js = rt.subscribe_collect(STATE, JointState, 1000)
        p = _replay(proc_manager, bags['own'], '--topics', SP, STATE, MEAS, '--exclude-topics', STATE,
                    '--qos-profile-overrides-path', over, '--start-offset', 0.5, '--playback-duration', 0.3)
        rt.wait_for_publishers(SP)
        info = []
        end = time.monotonic() + 20                  # (the node name arrives with the ROS graph, after DDS discovery)
        while not info and time.monotonic() < end:
            info = [i for i in rt.node.get_publishers_info_by_topic(SP) if i.node_name == 'replay']
            time.sleep(0.05)
        assert info and info[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        # (depth is not in the discovery data; deadline is)
        assert info[0].qos_profile.durability.name == 'TRANSIENT_LOCAL'
        assert info[0].qos_profile.deadline.nanoseconds == 2_000_000_000
        got = arr.wait(SP, len(window))
        assert p.wait(60) == 0, p.log_tail()
        time.sleep(0.3)
        assert not js
    assert [int(m.pose.position.x) for _, m in got] == window
    assert [int(m.pose.position.x) for _, m in arr.got[MEAS]] == [1000 + i for i in window]
    assert f'QoS override for {SP}: best_effort/transient_local/keep_last depth 7' in p.log_text()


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
