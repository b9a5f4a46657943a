"""Unit tests of replay's parts without processes: the playback clock (pause, resume, rate, step, loop anchoring on
a fake steady clock), the player loop, keyboard decoding and terminal handling on a pseudo-terminal, and the
rosbag2-format QoS override file."""
import os
import threading
import time

import pytest

from hexaglide_hil.recording import keyboard, qos_overrides
from hexaglide_hil.recording.player import PlaybackClock, Player

T0 = 1_700_000_000_000_000_000


class FakeMono:
    def __init__(self, t=0.0):
        self.t = t

    def __call__(self):
        return self.t


def test_bag_playback_clock_pause_resume_rate_step():
    m = FakeMono(5.0)
    c = PlaybackClock(T0, rate=1.0, monotonic=m)
    assert c.now() == T0                      # not started: waits at the start
    c.start(T0, wall=10.0)
    assert c.now() == T0                      # during the start delay
    m.t = 11.0
    assert c.now() == T0 + 1_000_000_000
    assert c.wall_of(T0 + 3_000_000_000) == pytest.approx(13.0)
    assert c.set_paused(True) and not c.set_paused(True)
    m.t = 20.0
    assert c.now() == T0 + 1_000_000_000      # frozen while paused
    c.set_paused(False)
    m.t = 21.0
    assert c.now() == T0 + 2_000_000_000      # continues where it stopped
    c.set_rate(2.0)
    m.t = 22.0
    assert c.now() == T0 + 4_000_000_000
    assert c.due_ns(T0 + 6_000_000_000) == 23_000_000_000
    assert c.toggle() is True
    c.jump(T0 + 9_000_000_000)                # a step while paused
    m.t = 30.0
    assert c.now() == T0 + 9_000_000_000
    with pytest.raises(ValueError):
        c.set_rate(0.0)


def test_bag_playback_clock_loop_continues_without_gap():
    m = FakeMono(0.0)
    c = PlaybackClock(T0, monotonic=m)
    c.start(T0, wall=0.0)
    c.continue_at(T0, T0 + 2_000_000_000)     # pass 2 starts exactly when pass 1's end was due
    assert c.wall_of(T0) == pytest.approx(2.0)
    assert c.due_ns(T0 + 500_000_000) == 2_500_000_000


def _messages(n=6, step_ns=2_000_000):
    return [(f'/t{i % 2}', T0 + i * step_ns, i) for i in range(n)]


def test_bag_player_plays_in_order_and_loops():
    got = []
    msgs = _messages()
    clock = PlaybackClock(T0)
    p = Player(lambda: iter(msgs), lambda k, t, x: got.append(x), clock, T0, msgs[-1][1], loop=True, max_loops=2)
    clock.start(T0)
    stats = p.run()
    assert got == list(range(6)) * 2
    assert stats.loops == 2 and stats.published == 12 and stats.per_topic == {'/t0': 6, '/t1': 6}
    assert len(stats.lateness) == 12 and stats.stepped == 0
    assert 'lateness p50' in stats.summary()


def test_bag_player_start_paused_steps_then_resumes():
    got = []
    msgs = _messages()
    clock = PlaybackClock(T0, paused=True)
    p = Player(lambda: iter(msgs), lambda k, t, x: got.append((x, clock.now())), clock, T0, msgs[-1][1])
    clock.start(T0)
    th = threading.Thread(target=p.run, daemon=True)
    th.start()
    time.sleep(0.2)
    assert got == []                                       # paused: nothing goes out
    assert p.play_next() and p.play_next()
    assert [x for x, _ in got] == [0, 1]
    assert got[1][1] == msgs[1][1]                          # the bag time jumped to the stepped message
    clock.set_paused(False)
    th.join(5.0)
    assert [x for x, _ in got] == list(range(6))
    assert p.stats.stepped == 2 and len(p.stats.lateness) == 4
    assert not p.play_next()                                # finished


def test_bag_player_play_next_only_while_paused_and_stop():
    msgs = [('/t', T0 + i * 1_000_000_000, i) for i in range(5)]
    clock = PlaybackClock(T0)
    p = Player(lambda: iter(msgs), lambda *a: None, clock, T0, msgs[-1][1])
    clock.start(T0)
    stop = threading.Event()
    th = threading.Thread(target=p.run, args=(stop.is_set,), daemon=True)
    th.start()
    time.sleep(0.1)
    assert not p.play_next()                                # playing
    stop.set()
    th.join(5.0)
    assert not th.is_alive() and p.stats.published == 1     # stopped while waiting for message 1


def test_bag_keyboard_decode_keys_and_split_sequences():
    assert keyboard.decode(b' \x1b[C\x1b[A\x1b[Bz') == (['toggle_paused', 'play_next', 'faster', 'slower'], b'')
    acts, rest = keyboard.decode(b' \x1b[')
    assert acts == ['toggle_paused'] and rest == b'\x1b['
    assert keyboard.decode(rest + b'C') == (['play_next'], b'')
    assert keyboard.decode(b'\x1b[D\x1bx') == ([], b'')       # unknown sequences are ignored


def test_bag_keyboard_control_on_a_pseudo_terminal_restores_it():
    import termios
    master, slave = os.openpty()
    try:
        assert keyboard.KeyboardControl.available(slave) and not keyboard.KeyboardControl.available(
            os.open(os.devnull, os.O_RDONLY))
        before = termios.tcgetattr(slave)
        actions = []
        kc = keyboard.KeyboardControl(slave, actions.append)
        kc.start()
        assert not termios.tcgetattr(slave)[3] & termios.ICANON   # cbreak: keys arrive one by one
        os.write(master, b' ')
        os.write(master, b'\x1b[C\x1b[B')
        end = time.monotonic() + 5
        while len(actions) < 3 and time.monotonic() < end:
            time.sleep(0.01)
        kc.stop()
        assert actions == ['toggle_paused', 'play_next', 'slower']
        assert termios.tcgetattr(slave) == before
    finally:
        os.close(master)
        os.close(slave)


def test_bag_qos_override_file_parsed_and_applied(tmp_path):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    f = tmp_path / 'qos.yaml'
    f.write_text('/a:\n  reliability: BEST_EFFORT\n  history: keep_all\n  deadline: {sec: 1, nsec: 5}\n'
                 '/b:\n  durability: transient_local\n  depth: 3\n  avoid_ros_namespace_conventions: true\n')
    over = qos_overrides.load_overrides(f)
    assert over == {'/a': {'reliability': 'best_effort', 'history': 'keep_all', 'deadline': (1, 5)},
                    '/b': {'durability': 'transient_local', 'depth': 3, 'avoid_ros_namespace_conventions': True}}
    base = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    a = qos_overrides.apply(base, over['/a'])
    assert a.reliability == ReliabilityPolicy.BEST_EFFORT and a.history == HistoryPolicy.KEEP_ALL
    assert a.deadline.nanoseconds == 1_000_000_005 and a.durability == base.durability
    b = qos_overrides.apply(base, over['/b'])
    assert b.durability == DurabilityPolicy.TRANSIENT_LOCAL and b.depth == 3 and b.reliability == base.reliability
    assert qos_overrides.describe(b) == 'reliable/transient_local/keep_last depth 3'


@pytest.mark.parametrize('text, why', [
    ('/a:\n  reliability: sometimes\n', "reliability: expected one of"),
    ('/a:\n  colour: red\n', "unknown QoS key 'colour'"),
    ('a:\n  depth: 1\n', 'absolute'),
    ('/a:\n  depth: -1\n', 'depth: expected an integer'),
    ('/a:\n  deadline: 2\n', 'deadline: expected {sec'),
    ('- /a\n', 'expected a mapping'),
    ('/a: [\n', 'not YAML'),
])
def test_bag_qos_override_errors_name_topic_and_key(tmp_path, text, why):
    f = tmp_path / 'bad.yaml'
    f.write_text(text)
    with pytest.raises(qos_overrides.QosOverrideError, match=None) as err:
        qos_overrides.load_overrides(f)
    assert why in str(err.value) and len(str(err.value).splitlines()) == 1
