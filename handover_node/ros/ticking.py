"""A fixed-rate tick on the node clock that works with every rclpy executor, on /clock too.

On wall time a :class:`Ticker` is an ordinary rclpy timer. On simulated time (``use_sim_time``)
rclpy 7.1's ``EventsExecutor`` never fires timers of the ``/clock``-driven clock, and the
``SingleThreadedExecutor`` that does costs about three times the CPU (and, on a loaded 2-core
machine, milliseconds of dispatch delay). There the ticker registers a jump callback on the node
clock instead: the node's TimeSource calls it, inside its ``/clock`` subscription callback, every
time the clock advances, and the ticker runs the tick when the clock has reached the next due time.
That is what an rcl timer does internally (its jump callback wakes the wait set); here the tick
runs at once, in the same executor callback, without the extra wake-up.

A ticker on simulated time can also *wait for its inputs* (``wait_for_inputs=True``): a due tick
is held until the node calls :meth:`Ticker.inputs_ready` (the inputs of that instant have
arrived) or, at the latest, until the next clock step, where it runs late, for the instant it was
due (:attr:`Ticker.tick_ns`: a late tick is stamped with its own time, never with the next
tick's). Two nodes ticking on
the same ``/clock`` then form a pipeline that takes one step, not two: the controller's tick at
``t`` uses the activations that psm_node computed at ``t``, as in the lock-step runner, instead
of racing them and using those of ``t - period``.

Timer semantics are kept: ticks are due every ``period`` on the clock's grid (integer
nanoseconds, no drift); if the clock skips several periods (a slow ``/clock``) one tick runs and
the missed ones are dropped, as rcl timers do; a clock that goes back (a looping bag) restarts
the grid at the new time.
"""

from __future__ import annotations

import time
from typing import Callable

from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node

from handover_node.ros.timing import TickTimes
from handover_node.schedule import TickGrid

__all__ = ['NodeTime', 'Ticker']


class NodeTime:
    """A node's clock read cheaply: on simulated time the time of its last jump, else wall time.

    On simulated time the node clock only moves when ``/clock`` does; a jump callback caches the
    new time (in integer nanoseconds) and calls the ``listeners`` with it, so reading the time
    costs no rclpy ``Time``. On wall time :meth:`now_ns` is the system clock the ROS clock reads.
    """

    def __init__(self, node: Node) -> None:
        """Register the jump callback on ``node``'s clock when it runs on simulated time."""
        self._clock = node.get_clock()
        self.sim_time = bool(node.get_parameter('use_sim_time').value)
        self.listeners: list = []
        self._now_ns = None
        self._handle = None
        if self.sim_time:
            threshold = JumpThreshold(min_forward=Duration(nanoseconds=1),
                                      min_backward=Duration(nanoseconds=-1),
                                      on_clock_change=True)
            self._handle = self._clock.create_jump_callback(threshold,
                                                            post_callback=self._on_jump)

    def _on_jump(self, _jump) -> None:
        """Cache the new time and tell the listeners."""
        self._now_ns = now_ns = self._clock.now().nanoseconds
        for listener in self.listeners:
            listener(now_ns)

    def now_ns(self) -> int:
        """Return the node clock's now (ns)."""
        if self.sim_time:
            return self._clock.now().nanoseconds if self._now_ns is None else self._now_ns
        return time.time_ns()

    def destroy(self) -> None:
        """Unregister the jump callback."""
        if self._handle is not None:
            self._handle.unregister()
            self._handle = None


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
    wait_for_inputs : bool
        Simulated time only: hold a due tick until :meth:`inputs_ready` or the next clock step.

    """

    def __init__(self, node: Node, period: float, callback: Callable[[], None],
                 wait_for_inputs: bool = False) -> None:
        if not period > 0:
            raise ValueError(f'period must be > 0 s, got {period!r}')
        self.period = float(period)
        self.grid = TickGrid(max(1, int(round(self.period * 1e9))))
        self._callback = callback
        self.time = NodeTime(node)
        self.sim_time = self.time.sim_time
        self.timer = None
        self.wait_for_inputs = bool(wait_for_inputs) and self.sim_time
        self._held = False
        self._ready = False
        self._due_ns: int | None = None
        #: ticks that ran on their inputs / late at the next clock step (wait_for_inputs)
        self.on_inputs = 0
        self.late = 0
        #: wall-clock intervals between consecutive ticks (s)
        self.periods = TickTimes()
        self._last_wall: float = -1.0
        if self.sim_time:
            self.time.listeners.append(self._on_jump)
        else:
            self.timer = node.create_timer(self.period, self._run)

    @property
    def mode(self) -> str:
        """Return 'clock' (jump callback on /clock time) or 'timer'."""
        return 'clock' if self.sim_time else 'timer'

    def _on_jump(self, now_ns: int) -> None:
        """Tick when due now that the node clock moved to ``now_ns`` (or hold the tick)."""
        if self._held:  # the inputs of the last step never came: run that tick now, late
            self._held = False
            self.late += 1
            self._run()
        if not self.grid.due(now_ns):
            return
        self._due_ns = now_ns
        if self.wait_for_inputs and not self._ready:
            self._held = True
        else:
            if self.wait_for_inputs:
                self.on_inputs += 1
            self._run()

    def now_ns(self) -> int:
        """Return the node clock's now (ns), cheaply (see :class:`NodeTime`)."""
        return self.time.now_ns()

    @property
    def tick_ns(self) -> int:
        """Return the instant (ns) of the tick that runs now: the clock time it fell due at.

        A tick held for its inputs that runs late, at the next clock step, is due at the step
        before; on wall time (and outside a tick on simulated time) this is the clock's now.
        """
        if self.sim_time and self._due_ns is not None:
            return self._due_ns
        return self.time.now_ns()

    def inputs_ready(self) -> None:
        """Tell the ticker that fresh inputs arrived: a held tick runs now."""
        if self._held:
            self._held = False
            self.on_inputs += 1
            self._run()
        else:
            self._ready = True

    def _run(self) -> None:
        """Run the callback and record the wall-clock interval since the last tick."""
        wall = time.perf_counter()
        if self._last_wall >= 0.0:
            self.periods.add(wall - self._last_wall)
        self._last_wall = wall
        self._ready = False
        self._callback()

    def period_values(self) -> dict:
        """Return the window's tick period p50/p99 (ms) for /diagnostics; start a new window."""
        p50, p99 = self.periods.percentiles_ms()
        self.periods.clear()
        return {'tick.period_p50_ms': f'{p50:.3f}', 'tick.period_p99_ms': f'{p99:.3f}'}

    def destroy(self) -> None:
        """Stop ticking (unregisters the jump callback or cancels the timer)."""
        self.time.destroy()
        if self.timer is not None:
            self.timer.cancel()
