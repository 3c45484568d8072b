"""Helpers of the handover_controller node tests: start the node as a subprocess."""

from __future__ import annotations

import sys

from psm_tools.procs import NodeProcess

__all__ = ['start_controller_node']


def start_controller_node(*args: str) -> NodeProcess:
    """Start the controller subprocess with these ROS arguments; wait for its start-up line.

    Raise RuntimeError with the node's log, the process stopped, if it does not start.
    """
    proc = NodeProcess([sys.executable, '-m', 'handover_node.controller_node', '--ros-args',
                        *args], name='handover_controller')
    if not proc.wait_for_output('handover_controller: .* Hz, commands on', timeout=30.0):
        out = proc.output
        proc.stop()
        raise RuntimeError(f'handover_controller did not start:\n{out}')
    return proc
