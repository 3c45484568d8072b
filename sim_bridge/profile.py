"""The profile of the reactive person: its preference, role, timing, patience (numpy-free).

A scenario with ``person.model: reactive`` gives these fields under ``person.profile``
(schema in ``docs/interfaces.md``; the person is :mod:`sim_bridge.reactive_person`). Every
field is checked when the scenario loads; a bad value raises a
:class:`~sim_bridge.errors.ScenarioError` naming ``person.profile.<field>``.

The timing defaults follow human-handover studies (``docs/negotiation.md`` cites them): a
receiver reacts to the giver's visible motion after about 0.3 s, moves the hand out in about
1 s, and meets the giver at about half the interpersonal distance (a hand about 0.5 m ahead of
a torso 1.1 m from the robot, extension 1 of the body model).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

from sim_bridge.errors import ScenarioError

__all__ = ['PREFERENCES', 'ROLES', 'PersonProfile', 'profile_from_dict']

#: The hand a person prefers to take the object with (the person's own left or right).
PREFERENCES = ('left', 'right', 'none')
#: ``leader``: shows a hand at once and waits for the robot; ``follower``: waits for the robot
#: to lead and offers the hand it heads to; ``undecided``: as a follower, but offers its own
#: preference once its patience is over.
ROLES = ('leader', 'follower', 'undecided')

#: field -> (lowest, highest) accepted value
_RANGES = {
    'firmness': (0.0, 1.0),
    'reaction_time': (0.05, 2.0),
    'motion_time': (0.2, 5.0),
    'reach': (0.5, 1.0),
    'patience': (0.0, 60.0),
    'change_of_mind': (0.0, 1.0),
    'belief_threshold': (0.5, 0.99),
    'rationality': (0.1, 200.0),
    'meet_distance': (0.0, 0.5),
}


@dataclasses.dataclass(frozen=True)
class PersonProfile:
    """Who the reactive person is.

    Attributes
    ----------
    preference : str
        The hand it would rather use: ``left``, ``right`` or ``none`` (then a hand drawn from the
        seed).
    firmness : float
        How firmly it holds its preference, in [0, 1]: with its hand out, it changes to the hand
        the robot heads to once its belief in that hand reaches
        ``belief_threshold + firmness * (1 - belief_threshold)`` (1: never).
    role : str
        One of :data:`ROLES`.
    reaction_time : float
        Delay (s) between the robot's motion or state and the person seeing it.
    motion_time : float
        Duration (s) of a hand movement (out, back, or from one hand to the other), minimum jerk.
    reach : float
        Extension of the offered hand, in [0.5, 1] (1: 0.5 m ahead of the torso).
    patience : float
        How long (s) a follower or an undecided person waits, after seeing the robot hold the
        object, for the robot to lead before offering its own preference.
    change_of_mind : float
        Probability, in [0, 1], that it changes to its other hand once, 0.5 to 2 s after its hand
        is out (drawn from the seed).
    belief_threshold : float
        The observer's probability of a hand at which it takes that hand as the robot's choice.
    rationality : float
        The observer's rationality ``beta`` (1/m) (:mod:`sim_bridge.observer`).
    meet_distance : float
        With its hand out, the person moves the hand to meet the gripper once the gripper is
        within this distance (m) of the hand (0: the hand stays where it is held).

    """

    preference: str = 'none'
    firmness: float = 0.5
    role: str = 'undecided'
    reaction_time: float = 0.3
    motion_time: float = 1.0
    reach: float = 1.0
    patience: float = 3.0
    change_of_mind: float = 0.0
    belief_threshold: float = 0.8
    rationality: float = 20.0
    meet_distance: float = 0.2

    def __post_init__(self) -> None:
        """Validate every field (ScenarioError naming ``person.profile.<field>``)."""
        for name, choices in (('preference', PREFERENCES), ('role', ROLES)):
            value = getattr(self, name)
            if value not in choices:
                raise ScenarioError(f'person.profile.{name}: expected one of {list(choices)}, '
                                    f'got {value!r}')
        for name, (lo, hi) in _RANGES.items():
            field = f'person.profile.{name}'
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ScenarioError(f'{field}: expected a finite number, got {value!r}')
            if not lo <= value <= hi:
                raise ScenarioError(f'{field}: must be in [{lo:g}, {hi:g}], got {value!r}')
            object.__setattr__(self, name, float(value))

    @property
    def yield_belief(self) -> float:
        """Return the belief in the robot's other hand at which the person changes to it."""
        return self.belief_threshold + self.firmness * (1.0 - self.belief_threshold)


def profile_from_dict(data: Any) -> PersonProfile:
    """Return the profile of a parsed ``person.profile`` mapping (errors name the field)."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f'person.profile: expected a mapping, got {data!r}')
    fields = [f.name for f in dataclasses.fields(PersonProfile)]
    unknown = sorted(str(k) for k in data if k not in fields)
    if unknown:
        raise ScenarioError(f'person.profile: unknown key(s) {unknown}, expected some of '
                            f'{fields}')
    return PersonProfile(**data)
