"""A polling wait helper, written once and tested (it must never return early)."""

from __future__ import annotations

import time
from typing import Callable, Optional, TypeVar

__all__ = ['wait_for', 'WaitTimeout']

T = TypeVar('T')


class WaitTimeout(TimeoutError):
    """The predicate did not become true within the timeout."""


def wait_for(predicate: Callable[[], T], timeout: float, period: float = 0.05,
             on_poll: Optional[Callable[[], None]] = None,
             raise_on_timeout: bool = False, what: str = 'condition') -> T:
    """Poll predicate until it returns a truthy value or timeout seconds have passed.

    The predicate is evaluated first immediately, then every `period` seconds, and once more at
    the deadline, so a condition that becomes true just before the deadline is still seen. The
    helper returns only when the predicate is truthy or the deadline has passed (monotonic clock).

    Parameters
    ----------
    predicate : callable
        Returns a truthy value when the wait is over; that value is returned.
    timeout : float
        Maximum wait (s), >= 0.
    period : float
        Polling period (s), > 0.
    on_poll : callable, optional
        Called before every evaluation (for example ``lambda: executor.spin_once(0.01)``); its
        run time counts towards the timeout.
    raise_on_timeout : bool
        Raise WaitTimeout instead of returning the last (falsy) value.
    what : str
        Description used in the timeout message.

    Returns
    -------
    object
        The last value of predicate (truthy on success, falsy on timeout).

    """
    if not timeout >= 0.0:
        raise ValueError(f'timeout: must be >= 0, got {timeout!r}')
    if not period > 0.0:
        raise ValueError(f'period: must be > 0, got {period!r}')
    deadline = time.monotonic() + timeout
    while True:
        if on_poll is not None:
            on_poll()
        value = predicate()
        if value:
            return value
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            break
        time.sleep(min(period, remaining))
    if raise_on_timeout:
        raise WaitTimeout(f'timed out after {timeout} s waiting for {what}')
    return value
