"""Unit scaling, config validation, CiA 402 helpers and the bus budget (no bus needed)."""
import numpy as np
import pytest

from hexaglide_kinematics.configio import ConfigError
from hexaglide_drivers import cia402 as ds
from hexaglide_drivers.budget import BusBudgetError, bus_budget, check_budget, frame_bits
from hexaglide_drivers.config import ip_period_encoding, load_drive_config


def test_units_round_trip_position_velocity_force():
    cfg = load_drive_config(overrides={"scaling": {"sign": [1, -1, 1, -1, 1, -1]}})
    sc = cfg.scaling
    lam = np.array([-0.9, -0.3, 0.0, 0.1234567, 0.5, 0.98])
    inc = sc.position_to_inc(lam)
    assert inc.dtype == np.int64
    # quantisation: one increment = feed / (counts * i)
    q = sc.feed_constant / (sc.counts_per_rev * sc.gear_ratio)
    np.testing.assert_array_less(np.abs(sc.inc_to_position(inc) - lam), q)
    assert inc[2] == int(sc.offset[2])                      # lambda = 0 -> the configured offset
    assert inc[1] < sc.offset[1] < inc[4] or sc.sign[1] < 0  # negative sign flips the direction
    assert sc.position_to_inc(np.full(6, 0.1))[1] < sc.offset[1]
    v = np.array([-3.5, -1.0, 0.0, 0.01, 1.0, 3.5])
    np.testing.assert_allclose(sc.inc_to_velocity(sc.velocity_to_inc(v)), v, atol=q.max())
    f = np.array([-1000.0, -250.0, 0.0, 3.3, 400.0, 999.0])
    pm = sc.force_to_permille(f)
    np.testing.assert_allclose(sc.permille_to_force(pm), f, atol=np.abs(sc.newton_per_permille).max() / 2 + 1e-9)
    # F = 2 pi T i / feed: rated torque 4.77 N m, i = 3, feed 0.125 m -> 1000 permille = 719.3 N
    assert abs(sc.newton_per_permille[0] * 1000 - 4.77 * 2 * np.pi * 3 / 0.125) < 1e-9
    lo, hi = sc.limits_to_inc(cfg.position_min, cfg.position_max)
    assert np.all(lo < hi)


def test_ip_period_encoding():
    assert ip_period_encoding(0.004) == (4, -3)
    assert ip_period_encoding(0.002) == (2, -3)
    assert ip_period_encoding(0.0025) == (25, -4)
    with pytest.raises(ConfigError, match="cycle.period"):
        ip_period_encoding(0.0041234567)


@pytest.mark.parametrize("over, key", [
    ({"bus": {"interface": "slcan_typo"}}, "bus.interface"),
    ({"bus": {"interface": "remote", "host": "0.0.0.0"}}, "bus.host"),
    ({"drives": {"node_ids": [1, 2, 3, 4, 5, 5]}}, "drives.node_ids"),
    ({"master": {"node_id": 3}}, "master.node_id"),
    ({"scaling": {"feed_constant": [0.1, 0.1]}}, "scaling.feed_constant"),
    ({"scaling": {"sign": [1, 1, 0, 1, 1, 1]}}, "scaling.sign"),
    ({"drives": {"heartbeat_loss_factor": 4.0}}, "drives.heartbeat_loss_factor"),
    ({"pdo": {"rpdo": [["target_position", "statusword"]]}}, "pdo.rpdo[0][1]"),
    ({"pdo": {"rpdo": [["target_position", "velocity_offset", "torque_offset", "controlword"]]}}, "pdo.rpdo[0]"),
    ({"pdo": {"rpdo": [["torque_offset", "controlword"]]}}, "pdo.rpdo"),
    ({"pdo": {"tpdo": [["torque_actual"]]}}, "pdo.tpdo"),
    ({"cycle": {"mode": "ip"}}, "pdo.rpdo"),          # IP needs ip_data (0x60C1:01) mapped
])
def test_config_errors_name_the_key(over, key):
    with pytest.raises(ConfigError) as e:
        load_drive_config(overrides=over)
    assert key in str(e.value)
    assert "expected" in str(e.value)


def test_frame_bits_and_field_notes_budget():
    assert frame_bits(0) == 55 and frame_bits(8) == 135
    cfg = load_drive_config(overrides={"pdo": {"rpdo": [["target_position", "torque_offset", "controlword"]]}})
    b = bus_budget(cfg)
    assert b.bits_per_cycle == 55 + 6 * (135 + 135) == 1675     # docs/drivers.md: SYNC + 6 x (8 B RPDO + 8 B TPDO)
    assert 0.42 < b.load < 0.43                                # 42 % at 250 Hz (+ heartbeats)
    default = bus_budget(load_drive_config())                 # + 4-byte velocity-offset RPDO
    assert 0.55 < default.load < 0.58 and default.ok


def test_bus_budget_refuses_over_budget_config_with_printed_table():
    cfg = load_drive_config(overrides={"cycle": {"period": 0.002}})   # 500 Hz with the velocity-offset RPDO: 112 %
    with pytest.raises(BusBudgetError) as e:
        check_budget(cfg)
    text = str(e.value)
    assert "REFUSED" in text and "RPDO2" in text and "SYNC" in text and "% load" in text


def test_cia402_decode_and_sequencing():
    assert ds.decode_state(0x0250) == ds.SWITCH_ON_DISABLED
    assert ds.decode_state(0x0231) == ds.READY
    assert ds.decode_state(0x0233) == ds.SWITCHED_ON
    assert ds.decode_state(0x1637) == ds.OPERATION_ENABLED
    assert ds.decode_state(0x0217) == ds.QUICK_STOP_ACTIVE
    assert ds.decode_state(0x0218) == ds.FAULT
    # SWITCH ON DISABLED -> READY -> SWITCHED ON -> OPERATION ENABLED
    seq = [ds.next_controlword(s, "enabled", 0, False, 6) for s in (ds.SWITCH_ON_DISABLED, ds.READY, ds.SWITCHED_ON)]
    assert seq == [ds.CW_SHUTDOWN, ds.CW_SWITCH_ON, ds.CW_ENABLE_OPERATION]
    # fault reset is a rising edge of bit 7: 0x80 after a word without bit 7, then bit 7 cleared again
    assert ds.next_controlword(ds.FAULT, "enabled", ds.CW_QUICK_STOP, True, 6) == ds.CW_FAULT_RESET
    assert ds.next_controlword(ds.FAULT, "enabled", ds.CW_FAULT_RESET, True, 6) == 0
    assert ds.next_controlword(ds.FAULT, "enabled", 0, False, 6) == 0       # no reset unless asked
    assert ds.next_controlword(ds.OPERATION_ENABLED, "halt", 0x0F, False, 6) == ds.CW_QUICK_STOP
    assert ds.next_controlword(ds.QUICK_STOP_ACTIVE, "enabled", 2, False, 6) == ds.CW_ENABLE_OPERATION
    assert ds.next_controlword(ds.QUICK_STOP_ACTIVE, "enabled", 2, False, 2) == ds.CW_DISABLE_VOLTAGE
    assert ds.command_of(0x0F) == "enable_operation" and ds.command_of(0x02) == "quick_stop"
    assert ds.command_of(0x06) == "shutdown" and ds.command_of(0x07) == "switch_on"
    assert ds.describe_emcy(0x2310) == "continuous over current"
    assert "current" in ds.describe_emcy(0x2399)


def test_user_units_from_the_drives_factor_objects():
    cfg = load_drive_config()
    sc = cfg.scaling
    raw = sc.inc_per_m.copy()
    # micrometres through the factor group: 393216 increments per 125000 um
    um = sc.for_drives(inc_per_unit=np.full(6, 393216 / 125000))
    np.testing.assert_allclose(um.inc_per_m, 1e6)
    np.testing.assert_allclose(um.inc_per_m_raw, raw)
    lam = np.array([-0.5, -0.1, 0.0, 0.001, 0.2, 0.9])
    np.testing.assert_allclose(um.inc_to_position(um.position_to_inc(lam)), lam, atol=1e-6)
    assert um.position_to_inc(np.zeros(6))[0] == round(sc.offset[0] * 125000 / 393216)   # offset in increments
    np.testing.assert_allclose(um.velocity_to_inc(np.full(6, 0.1)), 1e5)                    # um/s by default
    vel = um.for_drives(vel_inc_per_unit=np.full(6, 393216 / 1250))                       # 0.1 mm/s units
    np.testing.assert_allclose(vel.velocity_to_inc(np.full(6, 0.1)), 1e3)
    np.testing.assert_allclose(vel.position_to_inc(lam), um.position_to_inc(lam))


def test_drive_identity_and_eds_per_node_config():
    cfg = load_drive_config(overrides={"drives": {"eds": ["hexaglide_drive.eds"] * 3
                                                  + ["drive_profiles/ip_user_units.eds"] * 3,
                                                  "identity": {"serial": [1, 2, 3, 4, 5, 6]}}})
    assert cfg.eds[0].endswith("hexaglide_drive.eds") and cfg.eds[5].endswith("ip_user_units.eds")
    assert cfg.identity[0].product == 0x4C02 and cfg.identity[4].product == 0x4C07
    assert cfg.identity[4].revision == 0x00020003 and cfg.identity[2].serial == 3
    with pytest.raises(ConfigError, match=r"drives.eds\[1\].*expected an EDS/DCF"):
        load_drive_config(overrides={"drives": {"eds": ["hexaglide_drive.eds", "nope.eds"] + ["hexaglide_drive.eds"] * 4}})
    with pytest.raises(ConfigError, match="drives.identity.serial"):
        load_drive_config(overrides={"drives": {"identity": {"serial": [1, 2]}}})
    with pytest.raises(ConfigError, match="drives.error_control"):
        load_drive_config(overrides={"drives": {"error_control": "lss"}})


def test_device_state_table_and_option_codes():
    # every commanded transition of CiA 402 and its number; the automatic ones are not commands
    got = {number for number, _ in ds.DEVICE_TRANSITIONS.values()}
    assert got == {2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 16}
    assert ds.DEVICE_TRANSITIONS[(ds.OPERATION_ENABLED, "quick_stop")] == (11, ds.QUICK_STOP_ACTIVE)
    assert sorted(ds.QUICK_STOP_OPTIONS) == list(range(9))
    assert all(then == ds.SWITCH_ON_DISABLED for o, (_, then) in ds.QUICK_STOP_OPTIONS.items() if o <= 4)
    assert all(then == ds.QUICK_STOP_ACTIVE for o, (_, then) in ds.QUICK_STOP_OPTIONS.items() if o >= 5)
    assert sorted(ds.FAULT_REACTION_OPTIONS) == list(range(5)) and sorted(ds.ABORT_CONNECTION_OPTIONS) == [0, 1, 2, 3]


def test_error_register_bits_and_restricted_can_ids():
    from hexaglide_drivers import cia301 as co
    assert [co.error_register_bits(c) for c in (0x0000, 0x1000, 0x2310, 0x3210, 0x4210, 0x8130, 0x8700, 0x8611,
                                                0xFF01)] == [0, 0x01, 0x03, 0x05, 0x09, 0x11, 0x11, 0x21, 0x81]
    assert all(co.restricted_can_id(c) for c in (0x000, 0x07F, 0x101, 0x180, 0x581, 0x67F, 0x6E0, 0x701, 0x7FF))
    assert not any(co.restricted_can_id(c) for c in (0x080, 0x181, 0x201, 0x4FF, 0x57F, 0x680))
    assert co.split_map_entry(co.pdo_map_entry(0x6041, 0, 16)) == (0x6041, 0, 16)


def test_budget_counts_node_guarding_unless_heartbeat_only():
    b_auto = bus_budget(load_drive_config())
    b_hb = bus_budget(load_drive_config(overrides={"drives": {"error_control": "heartbeat"}}))
    assert "node guarding" in b_auto.table() and "node guarding" not in b_hb.table()
    assert b_auto.bits_per_second - b_hb.bits_per_second == pytest.approx(6 / 0.2 * frame_bits(0))
