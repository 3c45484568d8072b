"""Spin a node until SIGINT/SIGTERM without letting the signal tear the context down mid-callback.

rclpy's default signal handler shuts the context down from inside the signal, which can land in
the middle of `take_message`; the executor then raises a RuntimeError ("Unable to convert call
argument") instead of a clean KeyboardInterrupt, and the node exits with an error although it was
asked to stop. Here the signal only sets a flag; the loop finishes the current callback, then the
caller destroys the node and shuts down.
"""

from __future__ import annotations

import contextlib
import signal
from typing import Callable, Iterator, Optional, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

__all__ = ['EXECUTORS', 'init_without_signal_handlers', 'make_executor', 'spin_until_signal',
           'stop_on_signal', 'run_node']

#: Executor kinds of the nodes' ``executor`` parameter (and the benchmarks' ``--executor``).
EXECUTORS = ('events', 'single')


def make_executor(kind: str, **kwargs) -> Executor:
    """Return a new EventsExecutor (``'events'``) or SingleThreadedExecutor (``'single'``)."""
    if kind not in EXECUTORS:
        raise ValueError(f"executor: expected 'events' or 'single', got {kind!r}")
    return EventsExecutor(**kwargs) if kind == 'events' else SingleThreadedExecutor(**kwargs)


def init_without_signal_handlers(args: Optional[Sequence[str]] = None) -> None:
    """Initialise rclpy with its signal handlers off (use with :func:`spin_until_signal`)."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


@contextlib.contextmanager
def stop_on_signal() -> Iterator[Callable[[], bool]]:
    """Within the block, SIGINT/SIGTERM only set a flag; yield a function that reads it."""
    received: list = []

    def on_signal(signum, _frame) -> None:
        received.append(signum)

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield lambda: bool(received)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def spin_until_signal(executor, period: float = 0.1) -> None:
    """Spin `executor` in slices of `period` s until SIGINT or SIGTERM (or rclpy shutdown)."""
    with stop_on_signal() as stopped:
        while not stopped() and rclpy.ok():
            executor.spin_once(timeout_sec=period)


def run_node(node, executor) -> int:
    """Spin `node` on `executor` until a signal, then shut everything down; return 0."""
    executor.add_node(node)
    try:
        spin_until_signal(executor)  # short slices: EventsExecutor.spin() blocks signals
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
