"""The fixed-rate tick (handover_node.ros.ticking): the grid, and real /clock over real DDS.

The /clock test drives a node on simulated time with the EventsExecutor, which never fires rclpy
timers of a /clock-driven clock: the Ticker must tick on every due /clock step, at the clock's
time, and restart when the clock goes back.
"""

import time

import pytest

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from handover_node.ros.ticking import Ticker
from handover_node.schedule import TickGrid

MS = 1_000_000


def test_grid_ticks_every_period_and_drops_missed_ones():
    grid = TickGrid(4 * MS)
    times = [0, 1 * MS, 4 * MS, 6 * MS, 8 * MS, 9 * MS, 20 * MS, 23 * MS, 24 * MS]
    assert [grid.due(t) for t in times] == [True, False, True, False, True, False, True,
                                            False, True]
    # after the skip to 20 ms the grid stays on multiples of 4 ms: the next tick is 28 ms
    assert grid.next_ns == 28 * MS


def test_grid_first_call_ticks_and_a_clock_going_back_restarts_it():
    grid = TickGrid(4 * MS)
    assert grid.due(1000 * MS)
    assert not grid.due(1002 * MS)
    assert grid.due(1004 * MS)
    assert grid.due(10 * MS)          # a looping bag: back to 10 ms
    assert not grid.due(12 * MS)
    assert grid.due(14 * MS)


def test_grid_rejects_a_non_positive_period():
    with pytest.raises(ValueError, match='period_ns'):
        TickGrid(0)


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def _wait_subscribed(pub, executor) -> None:
    """Spin until the node under test subscribes to /clock (10 s at most)."""
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert pub.get_subscription_count() > 0, 'the node never subscribed to /clock'


def _sim_time_rig(name: str, **ticker_kwargs):
    """Return (node on /clock, clock source node, /clock publisher, tick times, 4 ms Ticker)."""
    node = rclpy.create_node(name, parameter_overrides=[Parameter('use_sim_time', value=True)])
    source = rclpy.create_node(name + '_clock_source')
    pub = source.create_publisher(Clock, '/clock', QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE))
    ticks = []
    ticker = Ticker(node, 0.004, lambda: ticks.append(node.get_clock().now().nanoseconds),
                    **ticker_kwargs)
    return node, source, pub, ticks, ticker


def _publish_clock(pub, ns: int) -> None:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
    pub.publish(msg)


@pytest.mark.parametrize('executor_cls', [EventsExecutor, SingleThreadedExecutor])
def test_ticker_follows_clock_on_every_executor(ros, executor_cls):
    node, source, pub, ticks, ticker = _sim_time_rig('ticker_test')
    assert ticker.mode == 'clock' and ticker.timer is None
    executor = executor_cls()
    executor.add_node(node)
    try:
        _wait_subscribed(pub, executor)
        # 100 s + 2 ms steps: a tick every second step, each at the clock time of that step
        for k in range(200):
            _publish_clock(pub, 100_000 * MS + 2 * MS * k)
            end = time.monotonic() + 0.01
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.002)
        got = [t - 100_000 * MS for t in ticks]
        assert len(got) >= 95, got
        assert all(t % (4 * MS) == 0 for t in got), got
        assert all(b - a >= 4 * MS for a, b in zip(got, got[1:])), got
        # the clock goes back (a looping bag): ticking restarts at the new time
        n_before = len(ticks)
        for k in range(20):
            _publish_clock(pub, 5_000 * MS + 4 * MS * k)
            end = time.monotonic() + 0.01
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.002)
        after = ticks[n_before:]
        assert len(after) >= 15 and all(5_000 * MS <= t < 6_000 * MS for t in after), after
        ticker.destroy()
        n_stopped = len(ticks)
        _publish_clock(pub, 7_000 * MS)
        end = time.monotonic() + 0.1
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        assert len(ticks) == n_stopped
    finally:
        executor.shutdown()
        node.destroy_node()
        source.destroy_node()


def test_ticker_is_a_timer_on_wall_time(ros):
    node = rclpy.create_node('ticker_wall_test')
    ticks = []
    ticker = Ticker(node, 0.01, lambda: ticks.append(time.monotonic()))
    assert ticker.mode == 'timer' and ticker.timer is not None
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        assert 25 <= len(ticks) <= 60, len(ticks)
    finally:
        executor.shutdown()
        node.destroy_node()


def test_ticker_waiting_for_inputs_runs_on_them_or_late_at_the_next_step(ros):
    node, source, pub, ticks, ticker = _sim_time_rig('ticker_wait_test', wait_for_inputs=True)
    stamps = []     # the instant each tick is for (what the nodes stamp their outputs with)
    ticker._callback = lambda: (ticks.append(node.get_clock().now().nanoseconds),
                                stamps.append(ticker.tick_ns))
    executor = EventsExecutor()
    executor.add_node(node)

    def step(ns: int) -> None:
        _publish_clock(pub, ns)
        end = time.monotonic() + 0.5
        while node.get_clock().now().nanoseconds != ns and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.005)
        assert node.get_clock().now().nanoseconds == ns

    try:
        _wait_subscribed(pub, executor)
        step(40 * MS)
        assert ticks == []                      # held: the inputs of 40 ms have not come
        ticker.inputs_ready()
        assert ticks == [40 * MS]               # ran on them, at 40 ms
        ticker.inputs_ready()                   # inputs before the step: the tick runs at once
        step(44 * MS)
        assert ticks == [40 * MS, 44 * MS]
        step(48 * MS)                           # no inputs: held ...
        assert len(ticks) == 2
        step(52 * MS)                           # ... and run late at the next step
        assert ticks[2] == 52 * MS and ticker.late == 1 and ticker.on_inputs == 2
        ticker.inputs_ready()                   # the 52 ms tick, held in turn, runs on inputs
        assert ticks[3:] == [52 * MS] and ticker.on_inputs == 3
        # the late tick is for the instant it fell due at: one tick per stamp, none twice
        assert stamps == [40 * MS, 44 * MS, 48 * MS, 52 * MS]
    finally:
        executor.shutdown()
        node.destroy_node()
        source.destroy_node()
