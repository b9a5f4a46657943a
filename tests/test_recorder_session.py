"""Multi-process: the installed `recorder` records a live 250 Hz HIL-like session; the bag is read back with
rosbags' AnyReader and with the mcap reader and compared message by message with what was published; it passes
`pymcap-cli doctor`; a SIGKILLed recorder's bag is recovered by the installed `reindex`."""
import json
import os
import signal
import sys
import time

import pytest
import yaml

from hexaglide_hil.recording import bag_check
from hexaglide_hil.recording.bag_testsession import BEST_EFFORT
from rosproc import params

pytestmark = pytest.mark.ros


def _start_session(proc_manager, tmp_path, duration, name='session', wait_topics=()):
    log = tmp_path / f'{name}.json'
    extra = [a for t in wait_topics for a in ('--wait-topic', t)]
    pub = proc_manager.start_cmd([sys.executable, '-m', 'hexaglide_hil.recording.bag_testsession', '--duration', str(duration),
                                  '--wait-subscribers', '1', *extra, '--log', str(log), '--linger', '1.0'], name=name)
    return pub, log


def _is_subsequence(sub, seq):
    it = iter(seq)
    return all(x in it for x in sub)


def _canonical_by_topic(messages):
    out = {}
    for m in messages:
        out.setdefault(m.topic, []).append(bag_check.canonical_sha1(m.data, m.msgtype))
    return out


def test_recorder_live_session_matches_published(proc_manager, tmp_path):
    rec = proc_manager.start('hexaglide_hil', 'recorder',
                             ros_args=params(bag_dir=str(tmp_path), session='live', diagnostics_period=0.0))
    # a second recorder at the same time, with include / exclude patterns
    sel = proc_manager.start('hexaglide_hil', 'recorder',
                             ros_args=params(bag_dir=str(tmp_path), session='selected', diagnostics_period=0.0,
                                             include=['^/hexaglide/sliders/', '^/hexaglide/session/'],
                                             exclude=['command$']))
    rec.wait_for_log('recording to', timeout=60)
    sel.wait_for_log('recording to', timeout=60)
    # both recorders subscribe the sliders' topics before the first cycle (discovery of the second one can take
    # seconds on a loaded machine)
    pub, log = _start_session(proc_manager, tmp_path, duration=3.0,
                              wait_topics=('/hexaglide/sliders/state=2', '/hexaglide/sliders/feedforward=2'))
    assert pub.wait(timeout=180) == 0, pub.log_tail()
    rec.stop()
    sel.stop()
    assert rec.clean_exit(), rec.log_tail()
    assert sel.clean_exit(), sel.log_tail()
    selected = bag_check.per_topic(bag_check.read_anyreader(tmp_path / 'selected'))
    assert set(selected) == {'/hexaglide/sliders/state', '/hexaglide/sliders/feedforward', '/hexaglide/session/info'}
    # (reliable, matched before the first cycle: every cycle)
    assert len(selected['/hexaglide/sliders/state']) == 750
    bag = tmp_path / 'live'
    published = {t: [h for h, _ in v] for t, v in json.loads(log.read_text()).items()}
    assert len(published['/hexaglide/sliders/state']) == 750

    any_msgs = bag_check.read_anyreader(bag)
    mcap_msgs = list(bag_check.read_mcap(bag))
    recorded = _canonical_by_topic(any_msgs)
    for topic, hashes in published.items():
        got = recorded.get(topic, [])
        if topic in BEST_EFFORT:
            # best-effort samples may be dropped by the middleware on this loaded machine: the recorded ones
            # must still be the published ones, in order
            assert _is_subsequence(got, hashes) and len(got) >= 0.5 * len(hashes), (topic, len(got))
        else:
            assert got == hashes, f'{topic}: recorded {len(got)} of {len(hashes)}'
    # the transient-local topic was published before the recorder subscribed: caught through durability
    assert len(recorded['/hexaglide/session/info']) == 1
    # the mcap reader sees the same messages (bytes), in the same per-topic order, with both timestamps
    by_any, by_mcap = bag_check.per_topic(any_msgs), bag_check.per_topic(mcap_msgs)
    assert set(by_any) == set(by_mcap)
    for topic in by_any:
        assert [m.data for m in by_any[topic]] == [m.data for m in by_mcap[topic]]
    lat = [(m.log_time - m.publish_time) / 1e9 for m in mcap_msgs if m.topic in published]
    assert all(-0.01 < x < 5.0 for x in lat), (min(lat), max(lat))     # logTime = receive, publishTime = source
    ok, text = bag_check.doctor(bag)
    assert ok, text

    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['message_count'] == len(mcap_msgs)
    tm = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    wrench_qos = tm['/hexaglide/balance/wrench']['topic_metadata']['offered_qos_profiles']
    assert wrench_qos and wrench_qos[0]['reliability'] == 'best_effort'
    assert tm['/hexaglide/session/info']['topic_metadata']['offered_qos_profiles'][0]['durability'] == \
        'transient_local'
    assert 'recording /hexaglide/balance/wrench [geometry_msgs/msg/WrenchStamped] best_effort' in rec.log_text()


def test_recorder_sigkill_then_reindex_keeps_all_but_last_second(proc_manager, tmp_path):
    rec = proc_manager.start('hexaglide_hil', 'recorder',
                             ros_args=params(bag_dir=str(tmp_path), session='killed', flush_period=0.5,
                                             diagnostics_period=0.0))
    rec.wait_for_log('recording to', timeout=60)
    pub, log = _start_session(proc_manager, tmp_path, duration=6.0)
    pub.wait_for_log('bag_testsession: publishing', timeout=120)
    time.sleep(3.5)
    t_kill = time.time_ns()
    os.kill(rec.pid, signal.SIGKILL)
    rec.popen.wait(10)
    assert pub.wait(timeout=180) == 0, pub.log_tail()
    bag = tmp_path / 'killed'
    assert not (bag / 'metadata.yaml').exists()

    rx = proc_manager.start('hexaglide_hil', 'reindex', args=[str(bag)])
    assert rx.wait(timeout=120) == 0, rx.log_tail()
    assert 'rebuilt' in rx.log_text()
    ok, text = bag_check.doctor(bag)
    assert ok, text
    recorded = _canonical_by_topic(bag_check.read_anyreader(bag))
    published = json.loads(log.read_text())
    checked = 0
    for topic, entries in published.items():
        old = [h for h, t_pub in entries if t_pub < t_kill - 1_000_000_000]
        got = recorded.get(topic, [])
        if topic in BEST_EFFORT:
            assert _is_subsequence(got, [h for h, _ in entries])
            continue
        assert got[:len(old)] == old, f'{topic}: {len(got)} recorded, {len(old)} published > 1 s before the kill'
        assert got == [h for h, _ in entries][:len(got)]       # nothing reordered, nothing foreign
        checked += len(old)
    assert checked >= 100        # (how many depends on how far the publisher keeps up on a loaded machine)


def test_recorder_stores_campaign_metadata_with_the_live_sea_state(proc_manager, tmp_path):
    """note / campaign_metadata parameters + the running sea_state node's parameters (fetched by the recorder)
    land in metadata.yaml custom_data and in the MCAP campaign record."""
    note = 'controller B: new pitch law, "run 3"'
    def quoted(text):          # a YAML string for rcl's parameter parser (as hil_session's ros_params quotes)
        return '"' + text.replace('"', '\\"') + '"'
    rec = proc_manager.start('hexaglide_hil', 'recorder', ros_args=params(
        bag_dir=str(tmp_path), session='campaign', diagnostics_period=0.0, note=quoted(note),
        campaign_metadata=quoted('{"campaign": "wt_2026_12", "run": 3}')))
    rec.wait_for_log('recording to', timeout=60)
    sea = proc_manager.start('hexaglide_hil', 'sea_state', ros_args=params(
        duration=4.0, **{'jonswap.seed': 7}, wait_for_subscribers=False))
    rec.wait_for_log(r'campaign: sea state from (/hexaglide)?/sea_state \(seed 7\)', timeout=120)
    time.sleep(1.0)
    rec.stop()
    sea.stop()
    assert rec.clean_exit(), rec.log_tail()
    bag = tmp_path / 'campaign'
    custom = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']['custom_data']
    assert custom['note'] == note and custom['campaign'] == 'wt_2026_12' and custom['run'] == '3'
    assert custom['robot_config_hash'].startswith('sha256:') and custom['sea_state_seed'] == '7'
    assert json.loads(custom['sea_state'])['jonswap.seed'] == 7
    assert custom['git_revision'] and custom['session'] == 'campaign'
    from hexaglide_hil.recording.campaign import read_campaign_records
    assert read_campaign_records(next(bag.glob('*.mcap'))) == custom
