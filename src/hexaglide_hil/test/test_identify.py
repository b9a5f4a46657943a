"""`identify BAG` on bags written here from the physics model (docs/identification.md): a session whose slider forces
and balance wrench are exactly tau_known + Y pi_true and Y_b pi_true of a known payload and known drives, with a
known command -> feedback delay, is identified back; bad bags give one line and exit code 2."""
import numpy as np
import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import serialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from sensor_msgs.msg import JointState

from hexaglide_hil.recording import identify
from hexaglide_hil.recording.bagio import INFINITE, BagWriter, BagWriterOptions
from hexaglide_hil.sea.setpoint_sources import build_source
from hexaglide_kinematics import load_robot
from hexaglide_kinematics.identification import Regressor, pi_from_body

ROBOT = load_robot()
RATE = 50.0
DELAY = 0.0075                        # [s] command -> feedback delay of the records (2 x 4 ms SYNC - 0.5 ms lag)
K_C = 1.0e6                           # the controller's belt_stiffness (config/controller.yaml)
TRUE_MASS, TRUE_COM = 12.5, np.array([0.02, -0.015, 1.05])
TRUE_INERTIA = np.array([[3.2, 0.05, 0.1], [0.05, 2.9, 0.0], [0.1, 0.0, 0.9]])
ARMATURE, VISCOUS, COULOMB = np.full(6, 6.0), np.linspace(40, 60, 6), np.linspace(30, 45, 6)


def _qos():
    return Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, INFINITE, INFINITE,
               QosLiveliness.AUTOMATIC, INFINITE, False)


def _js(t_ns, pos, vel, eff):
    m = JointState(name=[f"slider_{i}" for i in range(1, 7)], position=[float(x) for x in pos],
                   velocity=[float(x) for x in vel], effort=[float(x) for x in eff])
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
    return serialize_message(m)


def write_session(path, seconds: float = 32.0, move: bool = True, topics=("state", "command", "wrench")):
    """A session of the identification excitation (or at rest) with exact model data (module docstring)."""
    src = build_source({"source": "identification", "duration": seconds + 2.0, "ramp_time": 1.0,
                        "identification": {"design": "identification/excitation.yaml"}}, ROBOT)
    reg = Regressor(ROBOT)
    pi = np.concatenate([pi_from_body(TRUE_MASS, TRUE_COM, TRUE_INERTIA), ARMATURE, VISCOUS, COULOMB])
    t = np.arange(int(seconds * RATE)) / RATE + np.random.default_rng(0).uniform(-2e-3, 2e-3, int(seconds * RATE))
    t.sort()

    def state(tt):
        p, tw, ac = src.sample(tt if move else np.zeros_like(tt))
        lam, lamd, lamdd = ROBOT.slider_state(p, tw, ac)
        return p, tw, ac, lam, lamd, lamdd
    p, tw, ac, lam, lamd, lamdd = state(t)
    tau_known, Y = reg.forces(p, tw, ac, lamd, lamdd)
    force = tau_known + Y @ pi
    wrench = reg.balance(p, tw, ac, "platform") @ pi
    pc, twc, acc, lam_c, lamd_c, lamdd_c = state(t + DELAY)         # the command is DELAY ahead of the feedback
    tkc, Yc = reg.forces(pc, twc, acc, lamd_c, lamdd_c)
    motor_c = lam_c + (tkc + Yc @ pi) / K_C               # the motor side leads the carriage by the belt stretch
    w = BagWriter(path, BagWriterOptions(flush_period=0.0))
    t0 = 1_700_000_000_000_000_000
    kinds = {"state": ("/hexaglide/sliders/state", "sensor_msgs/msg/JointState"),
             "command": ("/hexaglide/sliders/command", "sensor_msgs/msg/JointState"),
             "wrench": ("/hexaglide/balance/wrench", "geometry_msgs/msg/WrenchStamped")}
    tops = {k: w.add_topic(*kinds[k], [_qos()]) for k in topics}
    for k in range(t.size):
        ns = t0 + int(t[k] * 1e9)
        if "state" in topics:       # the controller's carriage estimate (motor side - F / k_c) = the carriage
            w.write(tops["state"], _js(ns, lam[k], lamd[k], force[k]), ns + 100_000)
        if "command" in topics:
            w.write(tops["command"], _js(ns, motor_c[k], lamd_c[k], np.zeros(6)), ns + 100_000)
        if "wrench" in topics:
            m = WrenchStamped()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            m.header.frame_id = "hexaglide_platform"
            f, mo = m.wrench.force, m.wrench.torque
            f.x, f.y, f.z, mo.x, mo.y, mo.z = (float(x) for x in wrench[k])
            w.write(tops["wrench"], serialize_message(m), ns + 100_000)
    w.close()
    return path


@pytest.mark.timeout(180)
def test_identify_recovers_the_payload_drives_and_delay_of_a_model_session(tmp_path, capsys):
    bag = write_session(tmp_path / "session")
    out = tmp_path / "out"
    assert identify.main([str(bag), "--out", str(out)]) == 0
    print(capsys.readouterr().out)
    ov = yaml.safe_load((out / "overlay.yaml").read_text())
    pay, fr = ov["payload"], ov["friction"]
    assert pay["mass"] == pytest.approx(TRUE_MASS, rel=0.005)
    assert np.abs(np.asarray(pay["com"]) - TRUE_COM).max() < 0.002
    np.testing.assert_allclose(np.linalg.eigvalsh(pay["inertia"]), np.linalg.eigvalsh(TRUE_INERTIA), rtol=0.03)
    np.testing.assert_allclose(fr["viscous"], VISCOUS, rtol=0.1)
    np.testing.assert_allclose(fr["coulomb"], COULOMB, rtol=0.1)
    idn = ov["identification"]
    assert idn["physically_consistent"]
    assert idn["command_to_feedback_delay_s"] == pytest.approx(DELAY, abs=2e-4)
    assert ov["controller"]["ros__parameters"]["command_lead"] == pytest.approx(DELAY - 0.004, abs=2e-4)
    # the overlay is a robot config the controller loads (the identified payload replaces the config's)
    robot = load_robot(out / "overlay.yaml")
    assert robot.payload.mass == pytest.approx(pay["mass"])
    assert (out / "report.md").is_file() and (out / "forces.png").stat().st_size > 10_000
    assert (out / "balance.png").stat().st_size > 10_000


@pytest.mark.parametrize("case, expect", [
    ("missing", "missing topics /hexaglide/sliders/command, /hexaglide/balance/wrench"),
    ("short", "too short: "),
    ("rest", "not exciting: "),
])
@pytest.mark.timeout(120)
def test_bad_bags_give_one_line_and_exit_code_2(tmp_path, capsys, case, expect):
    if case == "missing":
        bag = write_session(tmp_path / "b", seconds=25.0, topics=("state",))
    elif case == "short":
        bag = write_session(tmp_path / "b", seconds=8.0)
    else:
        bag = write_session(tmp_path / "b", seconds=25.0, move=False)
    assert identify.main([str(bag), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("identify: ") and expect in err and "\n" not in err, err
    assert not (tmp_path / "out" / "overlay.yaml").exists()


def test_not_a_bag_is_one_line(tmp_path, capsys):
    assert identify.main([str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("identify: ") and "no such bag" in err and "\n" not in err
