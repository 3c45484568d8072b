"""The negotiation evaluation: the population, the agreement and conflict measures, the table."""

import numpy as np
import pytest

from psm_tools.negotiate import (agreement_time, conflicts, draw_person, draw_population,
                                 person_hand, summary_rows, summary_table)
from sim_bridge.reactive_person import Decision


def test_the_population_is_seeded_valid_and_mixed():
    """The same seed gives the same person; the population mixes roles and preferences."""
    assert draw_person(7) == draw_person(7)
    people = draw_population(30)
    assert {p.profile.role for p in people} == {'leader', 'follower', 'undecided'}
    assert {p.profile.preference for p in people} == {'left', 'right', 'none'}
    assert all(p.model == 'reactive' and 0.15 <= p.profile.reaction_time <= 0.6
               and 1.0 <= p.start.x <= 1.2 for p in people)
    assert len({p.seed for p in people}) == 30


def test_agreement_is_the_start_of_the_last_stretch_of_the_same_hand():
    """Agreement: from the first time after which both name the same hand to the end."""
    t = np.arange(6.0)
    robot = np.array(['', 'right', 'right', 'left', 'left', 'left'], dtype=object)
    person = person_hand(t, [Decision(0.5, 'right', 'follow'), Decision(2.5, 'left', 'yield')])
    assert list(person) == ['', 'right', 'right', 'left', 'left', 'left']
    assert agreement_time(t, robot, person) == 1.0
    person[4] = 'right'
    assert agreement_time(t, robot, person) == 5.0
    person[5] = 'right'
    assert agreement_time(t, robot, person) is None


def test_conflicts_count_onsets_of_both_committed_to_different_hands():
    """A conflict needs both committed, to different hands; each onset counts once."""
    robot = np.array(['right', 'right', '', 'right', 'right', 'left'], dtype=object)
    person = np.array(['left', 'left', 'left', 'left', 'right', 'left'], dtype=object)
    assert conflicts(robot, person) == 2
    assert conflicts(robot, robot) == 0


def _record(behaviour, role, outcome, transfer):
    """Return a minimal run record."""
    return {'behaviour': behaviour, 'role': role, 'outcome': outcome,
            'transfer_from_ready_s': transfer, 'agreement_from_ready_s': transfer,
            'conflicts': 1 if outcome == 'none' else 0, 'legible_after_s': None,
            'legibility': None, 'hand_moved_to_gripper_m': 0.0,
            'gripper_moved_after_hand_out_m': 0.1, 'path_length_m': 1.0,
            'jerk_integral': 1e5, 'limit_ratio': {'velocity': 0.5, 'jerk': 0.9}}


def test_summary_rows_by_role_and_behaviour_and_overall():
    """Success, medians over the successful runs and the worst limit ratio, per group."""
    records = [_record('psm_decisive', 'leader', 'left', 2.0),
               _record('psm_decisive', 'leader', 'right', 4.0),
               _record('psm_decisive', 'follower', 'none', None),
               _record('fsm', 'leader', 'dropped', None)]
    rows = {(r['role'], r['behaviour']): r for r in summary_rows(records)}
    lead = rows[('leader', 'psm_decisive')]
    assert lead['n'] == 2 and lead['success_%'] == 100.0 and lead['transfer_s'] == 3.0
    assert lead['max_limit_ratio'] == 0.9
    overall = rows[('all', 'psm_decisive')]
    assert overall['n'] == 3 and overall['success_%'] == pytest.approx(200 / 3)
    assert overall['conflicts'] == pytest.approx(1 / 3)
    assert rows[('leader', 'fsm')]['dropped'] == 1
    table = summary_table(summary_rows(records))
    assert table.splitlines()[0].startswith('| role | behaviour | n | success_% |')
    assert len(table.splitlines()) == 2 + len(rows)
