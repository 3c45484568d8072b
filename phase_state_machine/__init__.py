"""The phase-state machine (PSM): a continuous dynamical system that acts like a state machine.

Numpy only, no ROS. Seed: R. Deimel, "Timely Negotiation and Correction of Shared Intentions
With Body Motion" (stable heteroclinic channel networks with activations and phases).

Quick start::

    from phase_state_machine import Graph, PSMParams, PhaseStateMachine
    g = Graph(['a', 'b', 'c'], [('a', 'b'), ('b', 'c'), ('c', 'a')])
    psm = PhaseStateMachine(g, PSMParams(alpha=10.0), initial='a')
    psm.set_bias({'a->b': 5e-5, 'b->c': 5e-5, 'c->a': 5e-5})
    psm.advance(2.0)
    psm.dominant()
"""

from phase_state_machine.activations import normalized
from phase_state_machine.dynamics import Inputs, Model, rhs
from phase_state_machine.exceptions import GraphError, InputError, NumericalError, ParameterError
from phase_state_machine.graph import Graph, edge_name, parse_edge_name
from phase_state_machine.hybrid import nominal_duration
from phase_state_machine.machine import PhaseStateMachine
from phase_state_machine.params import PSMParams

__all__ = ['Graph', 'PSMParams', 'PhaseStateMachine', 'GraphError', 'ParameterError',
           'InputError', 'NumericalError', 'Inputs', 'Model', 'rhs', 'normalized',
           'edge_name', 'parse_edge_name', 'nominal_duration']
