"""A fixed-rate tick on the node clock that works with every rclpy executor, on /clock too.

On wall time a :class:`Ticker` is an ordinary rclpy timer. On simulated time (``use_sim_time``)
rclpy 7.1's ``EventsExecutor`` never fires timers of the ``/clock``-driven clock, and the
``SingleThreadedExecutor`` that does costs about three times the CPU (and, on a loaded 2-core
machine, milliseconds of dispatch delay). There the ticker registers a jump callback on the node
clock instead: the node's TimeSource calls it, inside its ``/clock`` subscription callback, every
time the clock advances, and the ticker runs the tick when the clock has reached the next due time.
That is what an rcl timer does internally (its jump callback wakes the wait set); here the tick
runs at once, in the same executor callback, without the extra wake-up.

Timer semantics are kept: ticks are due every ``period`` on the clock's grid (integer
nanoseconds, no drift); if the clock skips several periods (a slow ``/clock``) one tick runs and
the missed ones are dropped, as rcl timers do; a clock that goes back (a looping bag) restarts
the grid at the new time.
"""

from __future__ import annotations

from typing import Callable

from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node

__all__ = ['TickGrid', 'Ticker']


class TickGrid:
    """Due times every ``period_ns`` nanoseconds of a clock that only moves when told."""

    def __init__(self, period_ns: int) -> None:
        if period_ns <= 0:
            raise ValueError(f'period_ns must be > 0, got {period_ns!r}')
        self.period_ns = int(period_ns)
        self.next_ns = None

    def due(self, now_ns: int) -> bool:
        """Advance the grid to ``now_ns``; return True if a tick is due now.

        The first call ticks and starts the grid; a time before the last tick (the clock went
        back) restarts it there; several periods at once give one tick (the rest are dropped).
        """
        period, nxt = self.period_ns, self.next_ns
        if nxt is None or now_ns < nxt - period:
            self.next_ns = now_ns + period
            return True
        if now_ns < nxt:
            return False
        nxt += period
        if nxt <= now_ns:
            nxt += ((now_ns - nxt) // period + 1) * period
        self.next_ns = nxt
        return True


class Ticker:
    """Call ``callback()`` every ``period`` seconds of ``node``'s clock.

    Parameters
    ----------
    node : rclpy.node.Node
        Its ``use_sim_time`` parameter picks the mode: a timer (wall time) or a jump callback on
        the node clock (``/clock``).
    period : float
        Seconds (> 0).
    callback : callable
        Runs in the executor thread (inside the ``/clock`` callback on simulated time).

    """

    def __init__(self, node: Node, period: float, callback: Callable[[], None]) -> None:
        if not period > 0:
            raise ValueError(f'period must be > 0 s, got {period!r}')
        self.period = float(period)
        self.grid = TickGrid(max(1, int(round(self.period * 1e9))))
        self._callback = callback
        self._clock = node.get_clock()
        self.sim_time = bool(node.get_parameter('use_sim_time').value)
        self.timer = None
        self._jump_handle = None
        if self.sim_time:
            threshold = JumpThreshold(min_forward=Duration(nanoseconds=1),
                                      min_backward=Duration(nanoseconds=-1),
                                      on_clock_change=True)
            self._jump_handle = self._clock.create_jump_callback(
                threshold, post_callback=self._on_jump)
        else:
            self.timer = node.create_timer(self.period, callback)

    @property
    def mode(self) -> str:
        """Return 'clock' (jump callback on /clock time) or 'timer'."""
        return 'clock' if self.sim_time else 'timer'

    def _on_jump(self, _jump) -> None:
        """Post-jump callback of the node clock: tick when due."""
        if self.grid.due(self._clock.now().nanoseconds):
            self._callback()

    def destroy(self) -> None:
        """Stop ticking (unregisters the jump callback or cancels the timer)."""
        if self._jump_handle is not None:
            self._jump_handle.unregister()
            self._jump_handle = None
        if self.timer is not None:
            self.timer.cancel()
