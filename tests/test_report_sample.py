"""The shipped sample bag (bags/sample_hil_session): small, valid for independent tools, and the installed `report`
turns it into plots, a Markdown summary (with the campaign table and the balance wrench on the sea's time) and an HTML
page."""
import re
from pathlib import Path

import pytest

import yaml

from hexaglide_hil.recording import bag_check

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / 'bags' / 'sample_hil_session'
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
PLOTS = ('pose.png', 'tracking_error.png', 'sliders.png', 'drive_states.png', 'cycle_timing.png', 'balance_wrench.png')


def test_report_sample_bag_is_small_and_valid():
    files = list(SAMPLE.glob('*.mcap'))
    assert files and sum(f.stat().st_size for f in SAMPLE.iterdir()) <= 5 * 1024 * 1024
    meta = yaml.safe_load((SAMPLE / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    msgs = bag_check.read_anyreader(SAMPLE)
    assert len(msgs) == meta['message_count'] > 1000
    ok, text = bag_check.doctor(SAMPLE)
    assert ok, text


@pytest.mark.ros
def test_report_runs_on_sample_bag(proc_manager, tmp_path):
    out = tmp_path / 'report'
    p = proc_manager.start('hexaglide_hil', 'report', args=[str(SAMPLE), '--out', str(out), '--progress'])
    assert p.wait(timeout=240) == 0, p.log_tail()
    for png in PLOTS:
        data = (out / png).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 5000, png
    md = (out / 'summary.md').read_text()
    for section in ('## Campaign', '## Tracking error', '## Sliders', '## Real-time loop', '## Balance wrench',
                    '## Faults', '## Topics'):
        assert section in md
    assert 'sea time 0 at bag time' in md and 'sea clock on /diagnostics' in md       # the sea_state's clock
    assert '| sea state (/diagnostics) | JONSWAP Hs = 6 m' in md                       # the sea_state's status
    html = (out / 'index.html').read_text()
    assert '<table>' in html and all(f'src="{png}"' in html for png in PLOTS)
    rows = [line for line in md.splitlines() if line.startswith(('| x |', '| y |', '| z |', '| rot_'))]
    assert len(rows) == 6 and all('mm' in r or 'deg' in r for r in rows)
    assert sum(line.startswith('| slider_') for line in md.splitlines()) == 6
    for topic in ('/hexaglide/platform/pose', '/hexaglide/sliders/state', '/hexaglide/tracking_error'):
        assert not re.search(rf'`{re.escape(topic)}` \([^)]*\) not in the bag', md)     # not listed as missing
    assert 'missed deadlines: ' in md and 'missed deadlines: unknown' not in md
    assert 'report:' in p.log_text() and 'msg' in p.log_text()          # tqdm progress bar on stderr
