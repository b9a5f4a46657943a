"""Identification end to end in a simulated HIL session (docs/identification.md): ``hil_session --config
session_identification.yaml`` runs the ``sea_state`` source ``identification`` on a mock whose plant has its own
payload (config/identification/mock_truth.yaml: 12 kg where the controller believes 10 kg), then ``identify`` reads
the bag. Bounds are those the loaded test machine keeps (the full figures, on a 60 s run, are in the doc): the mass
within 3 %, the estimate physically consistent, the command -> feedback delay two SYNC periods +- 2 ms."""
from __future__ import annotations

import pytest
import yaml

pytestmark = pytest.mark.timeout(600)

DURATION = 30.0


@pytest.fixture(scope="module")
def identified(tmp_path_factory, request):
    from rosproc import ProcessManager, ros_env
    tmp = tmp_path_factory.mktemp("identify_session")
    pm = ProcessManager(ros_env(), tmp / "logs")
    request.addfinalizer(pm.stop_all)
    bags = tmp / "bags"
    p = pm.start("hexaglide_hil", "hil_session", ["--config", "session_identification.yaml", "--bags-dir", str(bags),
                                                  "--duration", str(DURATION), "--note", "identification test"],
                 log_path=tmp / "session.log")
    rc = p.wait(400)
    assert rc == 0, p.log_tail(80)
    bag = next(d for d in bags.iterdir() if (d / "metadata.yaml").exists())
    from hexaglide_hil.recording import identify
    rc = identify.main([str(bag), "--out", str(tmp / "out"), "--no-plots"])
    return rc, yaml.safe_load((tmp / "out" / "overlay.yaml").read_text()), tmp


def test_identify_finds_the_mocks_payload_mass_and_the_loop_delay(identified):
    rc, ov, tmp = identified
    assert rc == 0
    idn = ov["identification"]
    print(f"identified {ov['payload']['mass']:.3f} kg (true 12.0), delay {idn['command_to_feedback_delay_s'] * 1e3:.2f}"
          f" ms, condition {idn['condition_number']:.2f}")
    assert idn["physically_consistent"]
    assert ov["payload"]["mass"] == pytest.approx(12.0, rel=0.03)
    assert abs(idn["command_to_feedback_delay_s"] - 2 * idn["sync_period_s"]) < 0.002
    assert idn["condition_number"] < 20.0
    assert (tmp / "out" / "report.md").is_file()
