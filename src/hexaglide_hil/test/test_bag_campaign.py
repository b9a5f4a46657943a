"""Campaign metadata without processes: building it from the recorder parameters, the robot config hash, the
sea-state spec from a node's parameters, storage in metadata.yaml + MCAP records, survival of a torn file through
reindex, and the recorder engine fetching the sea-state node's parameters in-process."""
import json
import shutil
import time

import pytest
import yaml
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from hexaglide_hil.recording import campaign, reindex
from hexaglide_hil.recording.bagio import CUSTOM_DATA_RECORD, BagWriter, BagWriterOptions
from hexaglide_hil.recording.campaign import CampaignError
from rosproc import ros_env_fixture  # noqa: F401  (fixture)


def test_bag_campaign_build_precedence_and_auto_values():
    c = campaign.build(note='controller B, new blade pitch', session='run_7',
                       campaign_metadata='{"campaign": "wt_2026_12", "note": "ignored", "run": 7}',
                       revision=lambda: 'abc123-dirty')
    assert c['note'] == 'controller B, new blade pitch'            # the parameter wins over the mapping
    assert c['campaign'] == 'wt_2026_12' and c['run'] == '7'         # values are strings
    assert c['git_revision'] == 'abc123-dirty' and c['session'] == 'run_7'
    assert c['robot_config'].endswith('hexaglide.yaml') and c['robot_config_hash'].startswith('sha256:')
    assert 'sea_state' not in c                                      # comes from the node later
    c = campaign.build(campaign_metadata='note: from yaml\ngit_revision: v1.2\n', revision=lambda: 'x')
    assert c['note'] == 'from yaml' and c['git_revision'] == 'v1.2'
    c = campaign.build(sea_state='{source: jonswap, jonswap: {hs: 6, seed: 42}}', revision=lambda: 'x')
    assert json.loads(c['sea_state'])['jonswap']['hs'] == 6
    assert c['sea_state_seed'] == '42' and c['sea_state_origin'] == 'parameter sea_state'


@pytest.mark.parametrize('text', ['[1, 2]', '{unclosed', 'just text'])
def test_bag_campaign_bad_mapping_is_a_one_line_error(text):
    with pytest.raises(CampaignError) as err:
        campaign.build(campaign_metadata=text, revision=lambda: 'x')
    assert 'campaign_metadata' in str(err.value) and len(str(err.value).splitlines()) == 1


def test_bag_campaign_git_revision_of_this_checkout(tmp_path):
    rev = campaign.git_revision()
    assert rev.startswith('unknown') or len(rev.split('-')[0]) == 40
    assert campaign.git_revision(tmp_path).startswith('unknown (')


def test_bag_campaign_robot_config_hash_follows_values_not_formatting(tmp_path):
    from hexaglide_kinematics.configio import find_config
    src = find_config('hexaglide.yaml')
    _, ref = campaign.robot_config_hash()
    same = tmp_path / 'same.yaml'
    same.write_text('# a comment that changes nothing\n' + src.read_text())
    assert campaign.robot_config_hash(same)[1] == ref
    data = yaml.safe_load(src.read_text())
    data.setdefault('limits', {})['extra_marker_for_test'] = 1.0
    other = tmp_path / 'other.yaml'
    other.write_text(yaml.safe_dump(data))
    assert campaign.robot_config_hash(other)[1] != ref


def test_bag_campaign_seed_of_spec():
    assert campaign.seed_of({'source': 'jonswap', 'jonswap.seed': 3, 'regular.height': 6}) == '3'
    assert campaign.seed_of({'source': 'regular', 'jonswap': {'seed': 1}}) == ''
    assert campaign.seed_of({'waves': {'seed': 9}}) == '9'
    assert campaign.seed_of({'source': 'csv'}) == ''


def test_bag_campaign_sea_state_from_node_parameters_with_preset():
    base = {'note': ''}
    params = {'source': 'jonswap', 'preset': 'jonswap_default', 'jonswap.seed': 1, 'use_sim_time': False}
    c = campaign.with_sea_state(base, '/sea_state', params)
    spec = json.loads(c['sea_state'])
    assert 'use_sim_time' not in spec and spec['preset_file'].endswith('jonswap_default.yaml')
    assert isinstance(spec['preset_content'], dict)
    assert c['sea_state_origin'] == 'parameters of node /sea_state' and c['sea_state_seed']
    given = campaign.with_sea_state({'sea_state': '{"a": 1}'}, '/sea_state', params)
    assert given['sea_state'] == '{"a": 1}'                           # a given spec is kept


def _campaign_bag(path, n=50):
    data = campaign.build(note='torn', session=path.name, revision=lambda: 'rev1')
    w = BagWriter(path, BagWriterOptions(custom_data=data, flush_period=0.0))
    t = w.add_topic('/x', 'std_msgs/msg/String', [])
    for i in range(n):
        w.write(t, serialize_message(String(data=str(i))), 1_000 + i, 1_000 + i)
    return w, data


def test_bag_campaign_in_metadata_yaml_and_mcap_records(tmp_path):
    w, data = _campaign_bag(tmp_path / 'bag')
    w.update_custom_data({'sea_state': '{"source": "regular"}', 'sea_state_seed': ''})
    w.close()
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['custom_data']['note'] == 'torn' and meta['custom_data']['sea_state'] == '{"source": "regular"}'
    from mcap.reader import make_reader
    with open(tmp_path / 'bag' / 'bag_0.mcap', 'rb') as f:
        mds = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    assert mds[CUSTOM_DATA_RECORD]['sea_state'] == '{"source": "regular"}'        # the last record wins
    assert 'custom_data' in yaml.safe_load(mds['rosbag2']['serialized_metadata'])
    assert campaign.read_campaign(tmp_path / 'bag')['git_revision'] == 'rev1'
    assert campaign.read_campaign(tmp_path / 'bag' / 'metadata.yaml')['note'] == 'torn'
    assert campaign.read_campaign(tmp_path / 'bag' / 'bag_0.mcap')['note'] == 'torn'


def test_bag_campaign_survives_sigkill_through_reindex(tmp_path):
    w, data = _campaign_bag(tmp_path / 'live')
    w.update_custom_data({'note': 'updated while recording'})
    w.flush()
    torn = tmp_path / 'torn'
    torn.mkdir()
    shutil.copy(tmp_path / 'live' / 'live_0.mcap', torn / 'torn_0.mcap')     # as a SIGKILL leaves it
    w.close()
    assert campaign.read_campaign(torn)['note'] == 'updated while recording'  # stream scan of the torn file
    reindex.reindex(torn)
    meta = yaml.safe_load((torn / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['custom_data']['note'] == 'updated while recording'
    assert meta['custom_data']['robot_config_hash'] == data['robot_config_hash']


@pytest.mark.ros
def test_bag_campaign_probe_fetches_sea_state_node_parameters(ros_env):
    import os
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(os.environ['ROS_DOMAIN_ID']), signal_handler_options=SignalHandlerOptions.NO)
    try:
        sea = rclpy.create_node('sea_state', context=ctx)
        sea.declare_parameter('source', 'jonswap')
        sea.declare_parameter('jonswap.seed', 17)
        sea.declare_parameter('jonswap.hs', 6.0)
        rec = rclpy.create_node('recorder_probe', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(sea)
        ex.add_node(rec)
        got = {}
        probe = campaign.SeaStateProbe(rec, campaign.SEA_NODES, lambda n, p: got.update(node=n, params=p))
        end = time.monotonic() + 30
        while not got and time.monotonic() < end:
            probe.poll()
            ex.spin_once(timeout_sec=0.05)
        probe.close()
        assert got['node'] == '/sea_state'
        assert got['params']['jonswap.seed'] == 17 and got['params']['jonswap.hs'] == 6.0
        c = campaign.with_sea_state({}, got['node'], got['params'])
        assert c['sea_state_seed'] == '17'
        ex.shutdown()
        sea.destroy_node()
        rec.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
