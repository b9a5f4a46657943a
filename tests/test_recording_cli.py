"""The installed recording command-line tools (recorder, replay, report, reindex): ``--help`` prints help and exits
0 (the recorder does not start recording), a bad path gives one line on stderr and no traceback, and a bag's
``metadata.yaml`` is accepted wherever a bag directory is."""
import shutil
from pathlib import Path

import pytest

from rosproc import params

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / 'bags' / 'sample_hil_session'
TOOLS = ('recorder', 'replay', 'report', 'reindex')


def _output(p):
    """The process's output without the harness's command line."""
    return [ln for ln in p.log_text().splitlines()[1:] if ln.strip()]


@pytest.mark.parametrize('tool', TOOLS)
def test_recording_cli_help_exits_0(proc_manager, tmp_path, tool):
    p = proc_manager.start('hexaglide_hil', tool, args=['--help'], HEXAGLIDE_BAG_DIR=str(tmp_path / 'bags'))
    assert p.wait(60) == 0, p.log_tail()
    text = p.log_text()
    assert 'usage:' in text and 'Traceback' not in text
    assert not (tmp_path / 'bags').exists()                 # recorder --help records nothing


@pytest.mark.parametrize('tool, args, why', [
    ('replay', ['/no/such/bag'], 'no such bag'),
    ('report', ['/no/such/bag'], 'no such bag'),
    ('report', ['/no/such/a', '/no/such/b'], 'no such bag'),
    ('reindex', ['/no/such/bag'], 'no such bag'),
    ('replay', ['{file}'], 'not a bag'),
    ('report', ['{file}'], 'not a bag'),
    ('reindex', ['{file}'], 'not an MCAP file'),
    ('replay', ['{sample}', '--qos-profile-overrides-path', '/no/such.yaml'], 'cannot read QoS override file'),
    ('recorder', ['unexpected'], 'unexpected argument'),
])
def test_recording_cli_bad_path_is_one_line(proc_manager, tmp_path, tool, args, why):
    f = tmp_path / 'notes.txt'
    f.write_text('not a bag')
    p = proc_manager.start('hexaglide_hil', tool, args=[a.format(file=f, sample=SAMPLE) for a in args])
    assert p.wait(60) in (1, 2), p.log_tail()
    out = _output(p)
    assert len(out) == 1 and out[0].startswith(f'{tool}: ') and why in out[0], out


def test_recording_cli_recorder_bad_bag_dir_is_one_line(proc_manager, tmp_path):
    f = tmp_path / 'a_file'
    f.write_text('x')
    p = proc_manager.start('hexaglide_hil', 'recorder', ros_args=params(bag_dir=str(f), session='s'))
    assert p.wait(60) == 2, p.log_tail()
    out = _output(p)
    assert len(out) == 1 and out[0].startswith('recorder: bag directory') and 'cannot create' in out[0], out
    p = proc_manager.start('hexaglide_hil', 'recorder', ros_args=['-p', 'note:=a: b'])
    assert p.wait(60) == 2, p.log_tail()
    assert [ln for ln in _output(p) if ln.startswith('recorder:')] and 'Traceback' not in p.log_text()


def test_recording_cli_metadata_yaml_is_the_bag(proc_manager, tmp_path):
    p = proc_manager.start('hexaglide_hil', 'report', args=[str(SAMPLE / 'metadata.yaml'), '--out',
                                                             str(tmp_path / 'rep'), '--no-progress'])
    assert p.wait(240) == 0, p.log_tail()
    assert (tmp_path / 'rep' / 'summary.md').is_file() and (tmp_path / 'rep' / 'index.html').is_file()
    bag = tmp_path / 'copy'
    shutil.copytree(SAMPLE, bag)
    p = proc_manager.start('hexaglide_hil', 'reindex', args=[str(bag / 'metadata.yaml')])
    assert p.wait(120) == 0, p.log_tail()
    assert 'ok,' in p.log_text() and f'wrote {bag / "metadata.yaml"}' in p.log_text()
