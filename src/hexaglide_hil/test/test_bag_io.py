"""Unit tests of the rosbag2 MCAP writer, reindex and the report on small synthetic bags (no processes)."""
import re
import shutil
import time

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from hexaglide_hil.recording import bag_check, bagio, reindex
from hexaglide_hil.recording.bagio import BagWriter, BagWriterOptions, INFINITE

TYPES = ['geometry_msgs/msg/PoseStamped', 'trajectory_msgs/msg/MultiDOFJointTrajectory',
         'diagnostic_msgs/msg/DiagnosticArray', 'sensor_msgs/msg/JointState', 'geometry_msgs/msg/TwistStamped',
         'rcl_interfaces/msg/Log', 'std_msgs/msg/String']


def qos(rel=QosReliability.RELIABLE, dur=QosDurability.VOLATILE, depth=10):
    return Qos(QosHistory.KEEP_LAST, depth, rel, dur, INFINITE, INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)


@pytest.mark.parametrize('msgtype', TYPES)
def test_bag_definition_and_hash_match_rosbags_typestore(msgtype):
    """Full ros2msg text from the installed .msg files: same dependency set as rosbags generates, .msg text of
    the top-level type first, and the installed RIHS01 hash equals rosbags' computed one."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    text, h = bagio.type_info(msgtype)
    ref, _ = ts.generate_msgdef(msgtype, ros_version=2)
    deps = re.findall(r'^MSG: (\S+)$', text, re.M)
    assert sorted(deps) == sorted(re.findall(r'^MSG: (\S+)$', ref, re.M))
    assert len(deps) == len(set(deps))
    assert text.startswith(bagio.find_interface_file(msgtype, '.msg').read_text())
    assert all(line == '=' * 80 for line in re.findall(r'^=+$', text, re.M))
    assert h == ts.hash_rihs01(msgtype)


def test_bag_adapt_qos_like_rosbag2():
    rel, be = QosReliability.RELIABLE, QosReliability.BEST_EFFORT
    tl, vol = QosDurability.TRANSIENT_LOCAL, QosDurability.VOLATILE
    a = bagio.adapt_qos([qos(rel, tl, 1), qos(rel, tl, 5)])
    assert (a.reliability, a.durability) == (rel, tl) and a.depth >= 5
    a = bagio.adapt_qos([qos(rel, tl), qos(be, vol)])
    assert (a.reliability, a.durability) == (be, vol)
    a = bagio.adapt_qos([qos(rel, vol)])
    assert (a.reliability, a.durability) == (rel, vol)
    assert bagio.qos_from_yaml(bagio.qos_yaml([qos(be, tl, 7)])) == [qos(be, tl, 7)]


def _pose(i):
    m = PoseStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = 100 + i // 250, (i % 250) * 4_000_000
    m.header.frame_id = 'hexaglide_base'
    m.pose.position.x = 0.001 * i
    m.pose.orientation.w = 1.0
    return serialize_message(m)


def _write_bag(path, n=500, **opts):
    """n pose messages at 250 Hz (log time), a JointState every 10th, a latched String; returns written list."""
    w = BagWriter(path, BagWriterOptions(**opts))
    tp = w.add_topic('/hexaglide/platform/pose', 'geometry_msgs/msg/PoseStamped', [qos()])
    tj = w.add_topic('/hexaglide/sliders/state', 'sensor_msgs/msg/JointState', [qos(QosReliability.BEST_EFFORT)])
    ts = w.add_topic('/hexaglide/session/info', 'std_msgs/msg/String', [qos(dur=QosDurability.TRANSIENT_LOCAL)])
    t0 = 1_700_000_000_000_000_000
    written = []
    d = serialize_message(String(data='session'))
    w.write(ts, d, t0, t0 - 5)
    written.append(('/hexaglide/session/info', t0, t0 - 5, d))
    for i in range(n):
        t = t0 + (i + 1) * 4_000_000
        d = _pose(i)
        w.write(tp, d, t, t - 300_000)
        written.append(('/hexaglide/platform/pose', t, t - 300_000, d))
        if i % 10 == 0:
            js = serialize_message(JointState(name=['slider_1'], position=[0.01 * i], velocity=[0.0], effort=[1.0]))
            w.write(tj, js, t + 1000, t)
            written.append(('/hexaglide/sliders/state', t + 1000, t, js))
    return w, written


def test_bag_writer_roundtrip_anyreader_mcap_doctor(tmp_path):
    bag = tmp_path / 'session_a'
    w, written = _write_bag(bag)
    w.close()
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap' and meta['ros_distro'] == 'jazzy'
    assert meta['message_count'] == len(written)
    assert meta['relative_file_paths'] == ['session_a_0.mcap']
    assert {'compression_format', 'compression_mode', 'files', 'custom_data', 'duration', 'starting_time'} <= set(meta)
    tm = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert tm['/hexaglide/session/info']['topic_metadata']['offered_qos_profiles'][0]['durability'] == 'transient_local'
    assert tm['/hexaglide/platform/pose']['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    assert tm['/hexaglide/platform/pose']['message_count'] == 500

    any_msgs = bag_check.read_anyreader(bag)
    mcap_msgs = list(bag_check.read_mcap(bag))
    expect = sorted(written, key=lambda x: x[1])
    assert [(m.topic, m.log_time, m.data) for m in any_msgs] == [(e[0], e[1], e[3]) for e in expect]
    assert [(m.topic, m.log_time, m.publish_time, m.data) for m in mcap_msgs] == expect

    with open(bag / 'session_a_0.mcap', 'rb') as f:
        r = make_reader(f)
        assert r.get_header().profile == 'ros2'
        summ = r.get_summary()
        assert summ.statistics.message_count == len(written)
        assert all(s.encoding == 'ros2msg' for s in summ.schemas.values())
        for ch in summ.channels.values():
            assert ch.message_encoding == 'cdr'
            assert set(ch.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            yaml.safe_load(ch.metadata['offered_qos_profiles'])
        assert all(ci.compression == 'zstd' for ci in summ.chunk_indexes)
        md = list(r.iter_metadata())
        assert [m.name for m in md] == ['rosbag2']
        assert yaml.safe_load(md[0].metadata['serialized_metadata'])['message_count'] == len(written)
    ok, text = bag_check.doctor(bag)
    assert ok, text


def test_bag_split_by_size_and_duration(tmp_path):
    w, written = _write_bag(tmp_path / 'by_size', n=2000, max_bag_size=40_000, chunk_size=8_000)
    w.close()
    meta = yaml.safe_load((tmp_path / 'by_size' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert len(meta['files']) >= 3
    assert sum(f['message_count'] for f in meta['files']) == len(written)
    assert [m.data for m in bag_check.read_anyreader(tmp_path / 'by_size')] == \
        [e[3] for e in sorted(written, key=lambda x: x[1])]
    ok, text = bag_check.doctor(tmp_path / 'by_size')
    assert ok, text

    w, written = _write_bag(tmp_path / 'by_time', n=1000, max_bag_duration=1.0)   # 4 s of log time
    w.close()
    meta = yaml.safe_load((tmp_path / 'by_time' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert len(meta['files']) in (4, 5)
    assert all(f['duration']['nanoseconds'] < 1_000_000_000 for f in meta['files'])
    assert len(bag_check.read_anyreader(tmp_path / 'by_time')) == len(written)


def test_bag_flush_period_then_torn_copy_reindexes(tmp_path):
    """A copy of the file taken while the writer is still open (what SIGKILL leaves) holds every message written
    before the last flush; reindex makes it readable by AnyReader and valid for doctor."""
    bag = tmp_path / 'live'
    w, written = _write_bag(bag, n=300, flush_period=0.05)
    time.sleep(0.06)
    assert w.flush(if_older_than=0.05)
    n_flushed = len(written)
    t = 1_800_000_000_000_000_000
    w.write(w.topics['/hexaglide/platform/pose'], _pose(0), t, t)     # written, not flushed: may be lost
    torn = tmp_path / 'torn'
    torn.mkdir()
    shutil.copy(bag / 'live_0.mcap', torn / 'torn_0.mcap')
    w.close()
    reports = reindex.reindex(torn)
    assert reports[0].rebuilt and reports[0].messages >= n_flushed
    msgs = bag_check.read_anyreader(torn)
    assert [m.data for m in msgs[:n_flushed]] == [e[3] for e in sorted(written, key=lambda x: x[1])]
    ok, text = bag_check.doctor(torn)
    assert ok, text
    meta = yaml.safe_load((torn / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == reports[0].messages


@pytest.mark.parametrize('cut', [0.35, 0.6, 0.9, 0.999])
def test_bag_reindex_truncated_file(tmp_path, cut):
    bag = tmp_path / 'full'
    w, written = _write_bag(bag, n=1500, chunk_size=5_000)
    w.close()
    data = (bag / 'full_0.mcap').read_bytes()
    torn = tmp_path / 'cut'
    torn.mkdir()
    (torn / 'cut_0.mcap').write_bytes(data[:int(len(data) * cut)])
    assert not reindex.has_valid_summary(torn / 'cut_0.mcap')
    assert reindex.main([str(torn), '--keep-original']) == 0
    assert (torn / 'cut_0.mcap.orig').is_file()
    msgs = bag_check.read_anyreader(torn)
    expect = [e[3] for e in sorted(written, key=lambda x: x[1])]
    assert 0 < len(msgs) <= len(expect)
    assert [m.data for m in msgs] == expect[:len(msgs)]     # a prefix: nothing reordered or corrupted
    if cut >= 0.6:
        assert len(msgs) >= 0.5 * len(expect)
    if cut in (0.35, 0.999):                 # the validator is slow to start: two of the cuts
        ok, text = bag_check.doctor(torn)
        assert ok, text


def test_bag_reindex_valid_bag_keeps_files_and_rewrites_metadata(tmp_path):
    bag = tmp_path / 'ok'
    w, written = _write_bag(bag, n=200)
    w.close()
    before = (bag / 'ok_0.mcap').read_bytes()
    (bag / 'metadata.yaml').unlink()
    reports = reindex.reindex(bag)
    assert not reports[0].rebuilt
    assert (bag / 'ok_0.mcap').read_bytes() == before
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == len(written)
    assert len(bag_check.read_anyreader(bag)) == len(written)


def test_bag_writer_refuses_existing_bag_and_bad_options(tmp_path):
    w, _ = _write_bag(tmp_path / 'x', n=5)
    w.close()
    with pytest.raises(bagio.BagError, match='not empty'):
        BagWriter(tmp_path / 'x')
    with pytest.raises(bagio.BagError, match='compression'):
        BagWriter(tmp_path / 'y', BagWriterOptions(compression='gzip'))
    with pytest.raises(bagio.BagError, match='not found'):
        bagio.type_info('no_such_pkg/msg/Nothing')


def test_report_missing_topics_still_writes_plots(tmp_path):
    from hexaglide_hil.recording import report
    w, _ = _write_bag(tmp_path / 'partial', n=600)
    w.close()
    md, summ = report.make_report(tmp_path / 'partial', tmp_path / 'rep', progress=False)
    text = md.read_text()
    assert '/hexaglide/setpoint/trajectory' in summ['missing'] and '/hexaglide/tracking_error' in summ['missing']
    assert '## Missing topics' in text and '`/diagnostics`' in text
    assert 'rms' not in summ            # no setpoint: no tracking error can be computed
    for png in ('pose.png', 'tracking_error.png', 'sliders.png', 'drive_states.png', 'cycle_timing.png'):
        assert (tmp_path / 'rep' / png).stat().st_size > 1000


def test_report_computes_tracking_error_when_topic_missing(tmp_path):
    """Setpoint and measured pose only: error = measured - setpoint (controller's sign), known offset recovered."""
    import numpy as np
    from hexaglide_hil.recording import report, session_data
    w = BagWriter(tmp_path / 'err')
    tm = w.add_topic(session_data.T_POSE, 'geometry_msgs/msg/PoseStamped', [qos()])
    ts = w.add_topic(session_data.T_SP_POSE, 'geometry_msgs/msg/PoseStamped', [qos()])
    t0 = 1_700_000_000_000_000_000
    for i in range(500):
        t = t0 + i * 4_000_000
        for topic, dx, yaw in ((ts, 0.0, 0.0), (tm, -0.002, 0.01)):
            m = PoseStamped()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 1_000_000_000)
            m.pose.position.x = 0.1 * np.sin(i / 50) + dx
            m.pose.position.z = 0.98
            m.pose.orientation.z, m.pose.orientation.w = np.sin(yaw / 2), np.cos(yaw / 2)
            w.write(topic, serialize_message(m), t, t)
    w.close()
    md, summ = report.make_report(tmp_path / 'err', tmp_path / 'rep', progress=False)
    assert summ['rms']['x'] == pytest.approx(0.002, rel=1e-3)
    assert summ['rms']['rot_z'] == pytest.approx(0.01, rel=1e-3)      # R_meas R_set^T = Rz(0.01)
    assert summ['rms']['y'] == pytest.approx(0.0, abs=1e-9)
    assert 'computed: /hexaglide/platform/pose - /hexaglide/setpoint/pose' in md.read_text()
