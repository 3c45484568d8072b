"""The reactive person: profiles validated, it sees the robot late, follows, leads, yields."""

import numpy as np
import pytest

from sim_bridge.person import PersonPlayer
from sim_bridge.profile import PersonProfile
from sim_bridge.reactive_person import holds_object, person_stage, ReactivePerson, releases
from sim_bridge.scenario import ScenarioError, scenario_from_dict

RATE = 30.0
HOLD_AT = 1.0  # s: the robot is seen holding the object from here
START = np.array([0.45, 0.0, 0.35])


def _scenario(**profile):
    """Return a reactive scenario with the given profile fields."""
    return scenario_from_dict({'name': 'reactive', 'duration': 20.0, 'seed': 3,
                               'person': {'model': 'reactive', 'profile': profile}})


def _run(person, heading=None, until=8.0, lead_at=2.0, lead_time=1.5):
    """Play the person at 30 Hz; the robot holds the object, then heads to a hand from lead_at.

    Returns the sampled (t, left extension, right extension) rows.
    """
    rows = []
    goal = None if heading is None else person.goals(0.0)[heading]
    for k in range(int(until * RATE) + 1):
        t_ns = int(round(k / RATE * 1e9))
        t = t_ns * 1e-9
        if t >= HOLD_AT:
            person.see_state('holding', t_ns)
        s = 0.0 if goal is None else min(max((t - lead_at) / lead_time, 0.0), 1.0)
        tcp = START if goal is None else START + s * (goal - START)
        person.see_tcp(tcp, t_ns)
        person.sample(t_ns)
        st = person.state_at(t)
        rows.append((t, st.left, st.right))
    return np.array(rows)


def test_profile_fields_are_validated_naming_the_field():
    """A bad value fails with one line that names person.profile.<field>."""
    for field, value, match in (('role', 'boss', 'person.profile.role'),
                                ('preference', 'up', 'person.profile.preference'),
                                ('firmness', 1.5, r'person.profile.firmness: must be in'),
                                ('reaction_time', 'fast', 'person.profile.reaction_time'),
                                ('patience', -1.0, 'person.profile.patience')):
        with pytest.raises(ScenarioError, match=match):
            _scenario(**{field: value})
    with pytest.raises(ScenarioError, match=r"person.profile: unknown key\(s\) \['mood'\]"):
        _scenario(mood='happy')
    with pytest.raises(ScenarioError, match='person.model'):
        scenario_from_dict({'name': 'x', 'duration': 5.0, 'person': {'model': 'robot'}})
    with pytest.raises(ScenarioError, match=r'timeline\[0\].left: the reactive person'):
        scenario_from_dict({'name': 'x', 'duration': 5.0, 'person': {'model': 'reactive'},
                            'timeline': [{'t': 1.0, 'left': 1.0}]})
    assert PersonProfile(firmness=1.0).yield_belief == 1.0


def test_person_stage_follows_the_model():
    """A scripted scenario plays its timeline, a reactive one gets the reactive person."""
    scripted = scenario_from_dict({'name': 'x', 'duration': 5.0})
    assert type(person_stage(scripted)) is PersonPlayer
    assert isinstance(person_stage(_scenario()), ReactivePerson)


def test_dominant_states_read_as_holding_and_releasing():
    """Holding, its offers and an offer show the object held; offer->home is a release."""
    assert holds_object('holding') and holds_object('holding->offer_left')
    assert holds_object('offer_right') and holds_object('offer_left->holding')
    assert not holds_object('home') and not holds_object('at_object->holding')
    assert releases('offer_left->home') and not holds_object('offer_left->home')


def test_leader_offers_its_preference_a_reaction_time_after_seeing_the_object_held():
    """A leader's hand starts out one reaction time after the robot is seen holding."""
    person = ReactivePerson(_scenario(role='leader', preference='left', reaction_time=0.4,
                                      motion_time=1.0))
    rows = _run(person, until=4.0)
    (decision,) = person.decisions
    assert decision.hand == 'left' and decision.reason == 'lead'
    assert HOLD_AT + 0.4 <= decision.t <= HOLD_AT + 0.4 + 1.0 / RATE + 1e-9
    assert rows[rows[:, 0] <= decision.t, 1].max() == 0.0
    done = rows[rows[:, 0] >= decision.t + 1.0]
    np.testing.assert_allclose(done[:, 1], 1.0)
    np.testing.assert_allclose(done[:, 2], 0.0)


@pytest.mark.parametrize('heading', ['left', 'right'])
def test_follower_offers_the_hand_the_robot_heads_to(heading):
    """A follower without a preference offers the hand the gripper is visibly heading to."""
    person = ReactivePerson(_scenario(role='follower', preference='none', patience=10.0))
    _run(person, heading=heading)
    (decision,) = person.decisions
    assert decision.hand == heading and decision.reason == 'follow'
    assert 2.0 + 0.3 < decision.t < 2.0 + 1.5  # after its reaction time, before the arrival


def test_patience_runs_out_without_a_lead():
    """An undecided person offers its own hand once its patience is over."""
    person = ReactivePerson(_scenario(role='undecided', preference='right', patience=2.5))
    _run(person, until=6.0)
    (decision,) = person.decisions
    assert decision.hand == 'right' and decision.reason == 'patience'
    assert decision.t == pytest.approx(HOLD_AT + 0.3 + 2.5, abs=2.0 / RATE)


@pytest.mark.parametrize('firmness, yields', [(0.0, True), (1.0, False)])
def test_a_leader_yields_to_the_robot_unless_firm(firmness, yields):
    """A leader whose robot heads to its other hand changes to it, unless it holds firm."""
    person = ReactivePerson(_scenario(role='leader', preference='left', firmness=firmness,
                                      meet_distance=0.0))
    _run(person, heading='right', lead_at=3.0)
    hands = [d.hand for d in person.decisions]
    assert hands == (['left', 'right'] if yields else ['left'])
    if yields:
        assert person.decisions[1].reason == 'yield'


def test_change_of_mind_is_drawn_from_the_seed():
    """With change_of_mind 1 the person changes hands once, 0.5-2 s after its hand is out."""
    person = ReactivePerson(_scenario(role='leader', preference='left', change_of_mind=1.0,
                                      firmness=1.0))
    _run(person, until=8.0)
    first, second = person.decisions
    assert second.hand == 'right' and second.reason == 'change_of_mind'
    assert 1.0 + 0.5 <= second.t - first.t <= 1.0 + 2.0 + 1.0 / RATE
    again = ReactivePerson(_scenario(role='leader', preference='left', change_of_mind=1.0,
                                     firmness=1.0))
    _run(again, until=8.0)
    assert again.decisions == person.decisions


def test_a_seeded_choice_without_preference_is_deterministic():
    """Without a preference the leader's hand comes from the seed: the same for the same seed."""
    hands = set()
    for seed in range(8):
        s = scenario_from_dict({'name': 'r', 'duration': 9.0, 'seed': seed,
                                'person': {'model': 'reactive', 'profile': {'role': 'leader'}}})
        a, b = ReactivePerson(s), ReactivePerson(s)
        assert a.own == b.own
        hands.add(a.own)
    assert hands == {'left', 'right'}


def test_the_hand_meets_a_gripper_that_comes_near():
    """With the hand out and the gripper within meet_distance, the hand moves under it."""
    person = ReactivePerson(_scenario(role='leader', preference='right', meet_distance=0.2))
    goal = person.goals(0.0)['right']
    gripper = goal + np.array([-0.12, 0.0, 0.0])
    for k in range(int(6.0 * RATE)):
        t_ns = int(round(k / RATE * 1e9))
        if k / RATE >= HOLD_AT:
            person.see_state('holding', t_ns)
        person.see_tcp(START if k / RATE < 3.0 else gripper, t_ns)
        person.sample(t_ns)
    right = person.true_poses(6.0)[3]
    np.testing.assert_allclose(right, gripper - np.array([0.0, 0.0, 0.05]), atol=1e-6)


def test_a_hand_that_met_the_gripper_stays_while_the_gripper_releases_and_leaves():
    """A hand under the gripper has the object: it does not follow the gripper back."""
    person = ReactivePerson(_scenario(role='leader', preference='right', meet_distance=0.2))
    goal = person.goals(0.0)['right']
    gripper = goal + np.array([-0.12, 0.0, 0.0])
    leaving = gripper + np.array([-0.3, 0.0, 0.1])
    for k in range(int(9.0 * RATE)):
        t = k / RATE
        t_ns = int(round(t * 1e9))
        if t >= HOLD_AT:
            person.see_state('holding' if t < 6.5 else 'offer_right->home', t_ns)
        s = min(max((t - 6.5) / 1.0, 0.0), 1.0)      # from 6.5 s the gripper goes back
        person.see_tcp(START if t < 3.0 else gripper + s * (leaving - gripper), t_ns)
        person.sample(t_ns)
        if abs(t - 6.4) < 0.5 / RATE:
            met = person.true_poses(t)[3]
    assert person.met == 'right'
    np.testing.assert_allclose(met, gripper - np.array([0.0, 0.0, 0.05]), atol=1e-6)
    np.testing.assert_allclose(person.true_poses(9.0)[3], met, atol=1e-9)


def test_restart_forgets_what_was_seen_and_decided():
    """A clock that jumps back starts the person over: hands down, nothing decided."""
    person = ReactivePerson(_scenario(role='leader', preference='left'), start_ns=0)
    _run(person, until=4.0)
    assert person.decisions
    person.sample(0)
    person.sample(int(-1e9))
    assert person.restarts == 1 and not person.decisions and person.ready_at is None
    assert person.state_at(0.5).left == 0.0
