"""Limit filter: random, jumping and NaN reference streams never break a limit."""

import numpy as np
import pytest

from handover_node.motion.limits import JointLimits, LimitFilter
from handover_node.motion.config import LimitConfig


def check_stream(q: np.ndarray, lim: JointLimits, dt: float, q0: np.ndarray,
                 v0: np.ndarray) -> None:
    """Assert that a command stream (T, 7) respects every limit by finite differences."""
    assert np.all(np.isfinite(q))
    tol = 1e-6
    full = np.vstack([q0 - v0 * dt, q0, q])  # the measured start: (q, q̇, q̈ = 0)
    v = np.diff(full, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    j = np.diff(a, axis=0) / dt
    assert np.all(q >= lim.q_min - tol) and np.all(q <= lim.q_max + tol)
    assert np.all(np.abs(v) <= lim.v_max * (1 + tol))
    assert np.all(np.abs(a) <= lim.a_max * (1 + tol))
    assert np.all(np.abs(j[1:]) <= lim.j_max * (1 + tol))


@pytest.mark.parametrize('seed', range(4))
def test_random_jumps_and_nan_gaps(seed):
    rng = np.random.default_rng(seed)
    lim = JointLimits.franka(LimitConfig())
    dt = 1.0 / 250.0
    filt = LimitFilter(lim, dt)
    q0 = rng.uniform(lim.q_min, lim.q_max)
    v0 = rng.uniform(-0.5, 0.5, 7) * lim.v_max
    filt.reset(q0, v0)
    out = []
    ref = rng.uniform(lim.q_min - 0.3, lim.q_max + 0.3)
    for k in range(2500):
        r = rng.random()
        if r < 0.01:   # jump anywhere, also beyond the limits
            ref = rng.uniform(lim.q_min - 0.5, lim.q_max + 0.5)
        elif r < 0.02:  # NaN gap on some joints
            ref = np.where(rng.random(7) < 0.5, np.nan, ref)
        elif r < 0.03:
            ref = np.where(np.isfinite(ref), ref, rng.uniform(lim.q_min, lim.q_max))
        if k % 400 < 40:
            q, _, _ = filt.hold()
        else:
            q, _, _ = filt.step(ref, rng.normal(0, 3.0, 7))
        out.append(q)
    check_stream(np.array(out), lim, dt, q0, v0)


def test_tracks_static_target_and_holds():
    lim = JointLimits.franka(LimitConfig())
    filt = LimitFilter(lim, 0.004)
    filt.reset(np.zeros(7) + np.array([0, 0, 0, -1.5, 0, 1.5, 0]))
    target = np.array([0.5, -0.4, 0.3, -2.0, 0.2, 2.0, -0.5])
    for _ in range(1000):
        q, v, a = filt.step(target)
    assert np.max(np.abs(q - target)) < 1e-4
    filt.step(target + 1.0)
    for _ in range(200):
        q, v, a = filt.hold()
    assert np.max(np.abs(v)) < 1e-6 and np.max(np.abs(a)) < 1e-6


def test_reaches_limit_without_crossing():
    lim = JointLimits.franka(LimitConfig())
    dt = 0.004
    filt = LimitFilter(lim, dt)
    q0 = 0.5 * (lim.q_min + lim.q_max)
    filt.reset(q0, lim.v_max)  # full speed towards the upper limits
    out = [filt.step(lim.q_max + 1.0)[0] for _ in range(1500)]
    check_stream(np.array(out), lim, dt, q0, lim.v_max)
    assert np.all(out[-1] > lim.q_max - 0.02)


def test_bad_input_raises():
    filt = LimitFilter(JointLimits.franka(), 0.004)
    with pytest.raises(RuntimeError, match='reset'):
        filt.step(np.zeros(7))
    with pytest.raises(ValueError, match='q must'):
        filt.reset(np.full(7, np.nan))
    with pytest.raises(ValueError, match='dt'):
        LimitFilter(JointLimits.franka(), 0.0)


def test_reset_with_acceleration_continues_smoothly():
    lim = JointLimits.franka(LimitConfig())
    dt = 0.004
    a = LimitFilter(lim, dt)
    a.reset(np.array([0, 0, 0, -1.5, 0, 1.5, 0.0]))
    target = np.array([0.5, -0.4, 0.3, -2.0, 0.2, 2.0, -0.5])
    for _ in range(30):
        a.step(target)
    b = LimitFilter(lim, dt)
    b.reset(a.p, a.v, a.a)
    assert np.allclose(b.step(target)[0], a.step(target)[0])
    with pytest.raises(ValueError, match='ddq'):
        b.reset(a.p, a.v, np.zeros(3))


#: Periods (s) of the command rates the controller accepts with the limit filter's tick:
#: 2000 Hz (the node's highest rate), 1 kHz, 500 Hz, 250 Hz (the default), 100 Hz, 10 Hz.
PERIODS = (0.0005, 0.001, 0.002, 0.004, 0.01, 0.1)


def bang_bang_stream(filt: LimitFilter, lim: JointLimits, seconds: float) -> np.ndarray:
    """Return the commands of a reference jumping between the position limits every 0.25 s."""
    out = []
    steps = int(round(seconds / filt.dt))
    hop = max(1, int(round(0.25 / filt.dt)))
    for k in range(steps):
        ref = lim.q_max + 0.2 if (k // hop) % 2 == 0 else lim.q_min - 0.2
        out.append(filt.step(ref, np.where(ref > 0, 1.0, -1.0) * lim.v_max)[0])
    return np.array(out)


@pytest.mark.parametrize('dt', PERIODS)
def test_jerk_limit_holds_at_every_command_period(dt):
    """Jumping references never break the jerk limit, at 2 kHz, 1 kHz, 500 Hz, ... 10 Hz.

    At 250 Hz Franka's jerk limit is exactly twice the acceleration limit per period, so the
    acceleration bound implies the jerk bound; at shorter periods only the jerk clamp holds it.
    """
    lim = JointLimits.franka(LimitConfig())
    filt = LimitFilter(lim, dt)
    q0 = 0.5 * (lim.q_min + lim.q_max)
    filt.reset(q0)
    q = bang_bang_stream(filt, lim, 3.0 if dt < 0.01 else 20.0)
    check_stream(q, lim, dt, q0, np.zeros(7))
    full = np.vstack([q0, q0, q])
    jerk = np.abs(np.diff(full, n=3, axis=0)) / dt ** 3
    # the stream presses on the tighter of the jerk limit and the jerk that reversing a full
    # acceleration in one period takes, 2 A / dt (the binding one from 4 ms up)
    assert np.max(jerk / np.minimum(lim.j_max, 2.0 * lim.a_max / dt)) > 0.5


@pytest.mark.parametrize('dt', PERIODS)
def test_first_tick_from_rest_is_at_most_full_jerk(dt):
    """From rest towards a far target the first tick's acceleration is ``min(J dt, A)``.

    Below 2 ms the acceleration limit reached in one tick would break the jerk limit.
    """
    lim = JointLimits.franka(LimitConfig())
    filt = LimitFilter(lim, dt)
    filt.reset(0.5 * (lim.q_min + lim.q_max))
    _, _, a = filt.step(lim.q_max)
    assert np.allclose(np.abs(a), np.minimum(lim.j_max * dt, lim.a_max))


def run_towards_limit(joint: int, upper: bool, dt: float, distance: float,
                      seconds: float) -> tuple[np.ndarray, float, JointLimits]:
    """Run one joint at full speed towards a limit from ``distance``; return (q, limit, lim).

    The reference is 1 rad beyond the limit and the feed-forward velocity points at it, so only
    the braking of the remaining distance stops the joint. ``q`` is the stream checked by
    :func:`check_stream`.
    """
    lim = JointLimits.franka(LimitConfig())
    filt = LimitFilter(lim, dt)
    sign = 1.0 if upper else -1.0
    limit = (lim.q_max if upper else lim.q_min)[joint]
    q0 = 0.5 * (lim.q_min + lim.q_max)
    q0[joint] = limit - sign * distance
    v0 = np.zeros(7)
    v0[joint] = sign * lim.v_max[joint]
    filt.reset(q0, v0)
    ref = q0.copy()
    ref[joint] = limit + sign * 1.0
    dq_ref = np.zeros(7)
    dq_ref[joint] = sign * lim.v_max[joint]
    out = np.array([filt.step(ref, dq_ref)[0] for _ in range(int(round(seconds / dt)))])
    check_stream(out, lim, dt, q0, v0)
    return out, limit, lim


@pytest.mark.parametrize('dt', (0.001, 0.004, 0.01))
@pytest.mark.parametrize('upper', (True, False), ids=('upper', 'lower'))
@pytest.mark.parametrize('joint', range(7))
def test_position_braking_stops_at_each_joint_limit(joint, upper, dt):
    """At full speed 0.6 rad from a limit, pushed on by the feed-forward, no joint crosses it."""
    out, limit, _ = run_towards_limit(joint, upper, dt, 0.6, 2.0)
    travel = (1.0 if upper else -1.0) * (out[:, joint] - limit)
    assert travel.max() <= 0.0, f'joint {joint} crossed its limit by {travel.max():.4f} rad'
    assert travel[-1] > -0.05  # it ends close to the limit: the braking is not overly cautious


@pytest.mark.parametrize('dt', (0.001, 0.004))
@pytest.mark.parametrize('upper', (True, False), ids=('upper', 'lower'))
@pytest.mark.parametrize('joint', range(7))
def test_full_braking_from_the_last_safe_distance(joint, upper, dt):
    """From its full-acceleration braking distance ``v²/2A + vA/J`` a joint stops in time.

    Below the braking curve's half budget the filter must brake with the full acceleration
    limit: tracking the curve's velocity alone lags and overshoots the limit.
    """
    lim = JointLimits.franka(LimitConfig())
    v, a, j = lim.v_max[joint], lim.a_max[joint], lim.j_max[joint]
    out, limit, _ = run_towards_limit(joint, upper, dt, v * v / (2 * a) + v * a / j, 0.6)
    travel = (1.0 if upper else -1.0) * (out[:, joint] - limit)
    assert travel.max() <= 0.0, f'joint {joint} crossed its limit by {travel.max():.4f} rad'


def test_velocity_feedforward_removes_the_tracking_lag():
    """A reference moving at 0.5 rad/s is tracked with a lag far smaller with its velocity.

    Without the feed-forward the position loop lags by about ``w / kp``; with it the lag is
    (almost) gone.
    """
    lim = JointLimits.franka(LimitConfig())
    dt, w = 0.004, 0.5
    q0 = 0.5 * (lim.q_min + lim.q_max)
    lags = []
    for feedforward in (False, True):
        filt = LimitFilter(lim, dt)
        filt.reset(q0, np.full(7, w))
        for k in range(1, 251):
            ref = q0 + w * k * dt
            q, _, _ = filt.step(ref, np.full(7, w) if feedforward else None)
        lags.append(float(np.max(np.abs(ref - q))))
    assert lags[0] == pytest.approx(w / LimitConfig().kp, rel=0.2)
    assert lags[1] < 0.1 * lags[0]


def test_hold_is_a_first_order_velocity_loop():
    """A slow joint told to hold decelerates with ``a = −kv v`` on every tick (no limit active).

    The velocity loop's gain shapes every approach; far below the limits each tick's
    acceleration is exactly ``kv`` times the velocity error.
    """
    lim = JointLimits.franka(LimitConfig())
    filt = LimitFilter(lim, 0.004)
    filt.reset(0.5 * (lim.q_min + lim.q_max), np.full(7, 0.05))
    for _ in range(50):
        v = filt.v.copy()
        _, _, a = filt.hold()
        assert np.allclose(a, -LimitConfig().kv * v, rtol=1e-9, atol=1e-12)
    assert np.all(np.abs(filt.v) < 0.05 * np.exp(-2.0))


def test_a_nan_feedforward_is_ignored():
    """A NaN in the velocity reference drops that joint's feed-forward, not its command."""
    lim = JointLimits.franka(LimitConfig())
    a, b = LimitFilter(lim, 0.004), LimitFilter(lim, 0.004)
    q0 = 0.5 * (lim.q_min + lim.q_max)
    a.reset(q0)
    b.reset(q0)
    dq = np.where(np.arange(7) % 2 == 0, np.nan, 0.3)
    for _ in range(100):
        qa = a.step(q0 + 0.2, dq)[0]
        qb = b.step(q0 + 0.2, np.nan_to_num(dq))[0]
    assert np.all(np.isfinite(qa)) and np.array_equal(qa, qb)


def test_the_clip_count_counts_only_the_ticks_the_limits_shaped():
    lim = JointLimits.franka(LimitConfig())
    dt = 0.004
    f = LimitFilter(lim, dt, LimitConfig())
    q0 = 0.5 * (lim.q_min + lim.q_max)
    f.reset(q0)
    t = np.arange(250) * dt
    for tk in t:   # a slow sine, well inside every limit, with its velocity as feedforward
        f.step(q0 + 0.01 * np.sin(tk), 0.01 * np.cos(tk) * np.ones(7))
    assert f.clipped_ticks == 0
    f.step(q0 + 1.0)  # a 1 rad step: the tracker asks for more than the limits allow
    assert f.clipped_ticks == 1
    f.hold()          # holding does not count
    assert f.clipped_ticks == 1
