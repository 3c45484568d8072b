"""The configured cue -> (bias, greediness) mapping of handover_node.decision.mapping."""

import itertools

import numpy as np
import pytest
import yaml

from handover_node.decision.cues import CUE_NAMES
from handover_node.decision.mapping import compile_expression, CueMapping
from handover_node.errors import MappingError

STATES = ['home', 'at_object', 'holding', 'offer_left', 'offer_right']


def config_mapping(repo_root):
    """Return (states, transitions, mapping spec) of config/handover.yaml."""
    data = yaml.safe_load((repo_root / 'config' / 'handover.yaml').read_text())
    return data['graph']['states'], [tuple(t) for t in data['graph']['transitions']], \
        data['mapping']


def cues(**kw):
    """Return a full cue dict (zeros unless given)."""
    out = dict.fromkeys(CUE_NAMES, 0.0)
    out.update(kw)
    return out


@pytest.mark.parametrize('text, value', [
    ('1 + 2 * 3', 7.0), ('(1 + 2) * 3', 9.0), ('-2 - -3', 1.0), ('2 * -a', -1.0),
    ('a * (1 - b)', 0.125), ('min(a, b, 0.1)', 0.1), ('max(a, b)', 0.75),
    ('clip(a * 10, 0, 1)', 1.0), ('1e-3 + .5', 0.501), ('+a', 0.5), ('a - b - a', -0.75),
])
def test_expression_evaluation(text, value):
    """The tiny evaluator follows the usual precedence and associativity."""
    fn, used = compile_expression(text, ['a', 'b'], 'f')
    assert fn({'a': 0.5, 'b': 0.75}) == pytest.approx(value)


@pytest.mark.parametrize('text, match', [
    ('a +', 'expected a number'), ('(a', "expected '\\)'"), ('a b', 'expected an operator'),
    ('a / 2', "unexpected character '/'"), ('__import__(1)', 'unknown function'),
    ('c * 2', "unknown name 'c'"), ('clip(a, 1)', 'takes 3'), ('', 'expected a number'),
])
def test_expression_errors_name_the_field(text, match):
    """Syntax errors and unknown names raise MappingError naming the field."""
    with pytest.raises(MappingError, match='^mapping.bias\\[x\\]: .*' + match):
        compile_expression(text, ['a', 'b'], 'mapping.bias[x]')


def test_validation_names_the_field(repo_root):
    """A misspelt cue, transition or state in the config names the field."""
    states, transitions, spec = config_mapping(repo_root)
    bad = dict(spec, bias=dict(spec['bias']))
    bad['bias']['holding->offer_left'] = 'b_reach * extention_left'
    with pytest.raises(MappingError, match=r"mapping.bias\['holding->offer_left'\]: unknown "
                       r"name 'extention_left'"):
        CueMapping(states, transitions, CUE_NAMES, bad)
    bad = dict(spec, bias={'holding->offer_middle': 0.1})
    with pytest.raises(MappingError, match="unknown transition 'holding->offer_middle'"):
        CueMapping(states, transitions, CUE_NAMES, bad)
    bad = dict(spec, greediness={'offer_up': 1.0})
    with pytest.raises(MappingError, match=r"mapping.greediness\['offer_up'\]: unknown state"):
        CueMapping(states, transitions, CUE_NAMES, bad)
    with pytest.raises(MappingError, match=r"mapping.gains\['g_abort'\]"):
        CueMapping(states, transitions, CUE_NAMES, dict(spec, gains={'g_abort': 'x'}))
    with pytest.raises(MappingError, match='mapping.biases: unknown key'):
        CueMapping(states, transitions, CUE_NAMES, dict(spec, biases={}))
    with pytest.raises(MappingError, match='mapping.bias_range'):
        CueMapping(states, transitions, CUE_NAMES, dict(spec, bias_range=[1, 0]))


def evaluate(repo_root, **kw):
    """Evaluate the project mapping; return ({edge: bias}, {state: g})."""
    states, transitions, spec = config_mapping(repo_root)
    m = CueMapping(states, transitions, CUE_NAMES, spec)
    b, g = m.evaluate(cues(**kw))
    return dict(zip(m.edges, b)), dict(zip(states, g))


def test_starting_mapping_of_architecture_table(repo_root):
    """The project mapping reproduces the architecture.md table."""
    b, g = evaluate(repo_root, readiness=1.0, facing=1.0, proximity=1.0)
    # ready, no hand: a creep to both offers (the shipped b_lead 0: no lean)
    assert 0 < b['holding->offer_left'] == b['holding->offer_right'] < 0.02
    assert 0.0 <= g['offer_left'] == g['offer_right'] <= 1.0  # halting: creeps on the bias
    states, transitions, spec = config_mapping(repo_root)
    m = CueMapping(states, transitions, CUE_NAMES, spec)
    edges = {e: k for k, e in enumerate(m.edges)}
    # with a lean, towards the robot's preferred hand (the person's right)
    bias, _ = m.evaluate(cues(readiness=1.0, facing=1.0, proximity=1.0), {'b_lead': 0.004})
    assert 0 < bias[edges['holding->offer_left']] < bias[edges['holding->offer_right']] < 0.02
    for decisiveness, greedy in ((1.0, True), (0.0, False)):
        bias, greed = m.evaluate(cues(readiness=1.0, facing=1.0, proximity=1.0),
                                 {'decisiveness': decisiveness})
        right, left = states.index('offer_right'), states.index('offer_left')
        assert bool(greed[right] >= 5.0) is greedy and greed[left] == g['offer_left']
        assert bool(bias[edges['holding->offer_right']] > 0.1) is greedy
    assert m.gains['decisiveness'] == 0.0  # an override does not change the gain
    b, g = evaluate(repo_root, readiness=1.0, extension_left=1.0)
    assert b['holding->offer_left'] > 10 * b['holding->offer_right']
    assert 5.0 <= g['offer_left'] <= 8.0 and g['offer_right'] <= 0.0
    b, g = evaluate(repo_root, readiness=1.0, extension_right=1.0)
    assert 5.0 <= g['offer_right'] <= 8.0 and g['offer_left'] <= 0.0
    b, g = evaluate(repo_root, readiness=1.0, extension_left=1.0, extension_right=1.0)
    assert g['offer_left'] == pytest.approx(8.0) and g['offer_right'] == pytest.approx(8.0)
    # both out: both reach, and the robot's preferred hand (the person's right) breaks the tie
    assert b['holding->offer_right'] == pytest.approx(b['holding->offer_left'] + 0.1)
    assert b['holding->offer_left'] > 0.1
    b, g = evaluate(repo_root, readiness=0.0, extension_left=1.0)
    # abort: reverse and balance (g <= -2; tuned to -4 for a quicker withdrawal, see README)
    assert b['holding->offer_left'] == 0.0 and -5.0 <= g['offer_left'] <= -2.0
    assert b['offer_left->holding'] > 0.1  # abort after a completed reach
    b, g = evaluate(repo_root, readiness=1.0, extension_left=1.0, contact_left=1.0)
    assert b['offer_left->home'] > 0.1 and b['offer_right->home'] == 0.0
    assert b['home->at_object'] > 0 and b['at_object->holding'] > 0


def test_mapping_bounded_on_cue_grid(repo_root):
    """On a grid of cue values the outputs stay finite and inside the configured ranges."""
    states, transitions, spec = config_mapping(repo_root)
    m = CueMapping(states, transitions, CUE_NAMES, spec)
    for vals in itertools.product([0.0, 0.3, 1.0], repeat=5):
        c = cues(readiness=vals[0], extension_left=vals[1], extension_right=vals[2],
                 contact_left=vals[3], contact_right=vals[4])
        b, g = m.evaluate(c)
        assert np.all(np.isfinite(b)) and np.all(np.isfinite(g))
        assert np.all((b >= m.bias_range[0]) & (b <= m.bias_range[1]))
        assert np.all((g >= m.greediness_range[0]) & (g <= m.greediness_range[1]))


@pytest.mark.parametrize('bias_range, greediness_range', [
    (None, None), ([-0.5, 0.25], [-2.0, 3.0])], ids=('default', 'configured'))
def test_outputs_are_clipped_to_their_ranges(bias_range, greediness_range):
    """Expressions beyond the ranges give the range's ends; values inside pass unchanged.

    The configured expressions stay inside the ranges on their own, so the clip is checked
    with expressions that leave them: a cue times 100 and minus 100.
    """
    spec = {'bias': {'home->at_object': '100 * readiness', 'at_object->holding': '-100',
                     'holding->offer_left': '0.1 * readiness'},
            'greediness': {'home': '100 * readiness', 'holding': '-100 * readiness',
                           'offer_left': '0.5'}}
    if bias_range is not None:
        spec.update(bias_range=bias_range, greediness_range=greediness_range)
    transitions = [('home', 'at_object'), ('at_object', 'holding'), ('holding', 'offer_left')]
    m = CueMapping(STATES, transitions, CUE_NAMES, spec)
    b_lo, b_hi = bias_range or (-1.0, 1.0)
    g_lo, g_hi = greediness_range or (-5.0, 20.0)
    b, g = m.evaluate(cues(readiness=1.0))
    assert b.tolist() == [b_hi, b_lo, pytest.approx(0.1)]
    assert g.tolist() == [g_hi, 1.0, g_lo, 0.5, 1.0]  # at_object, offer_right: the default 1


@pytest.mark.parametrize('bad', ([0.0, 1.0, 2.0], [0.0], ['a', 1.0], [True, 2.0], [1.0, 1.0],
                                 [2.0, 1.0], (0.5, None), 1.0))
@pytest.mark.parametrize('field', ('bias_range', 'greediness_range'))
def test_a_range_must_be_two_numbers_lo_below_hi(field, bad):
    """A range of the wrong length, with a non-number or a bool, or lo >= hi names the field."""
    with pytest.raises(MappingError, match=f'^mapping.{field}: expected \\[lo, hi\\]'):
        CueMapping(STATES, [('home', 'at_object')], CUE_NAMES, {field: bad})
    CueMapping(STATES, [('home', 'at_object')], CUE_NAMES, {field: [-1, 2.5]})


def test_gain_changes_at_run_time(repo_root):
    """set_gain changes the result; unknown gains and non-finite values are rejected."""
    states, transitions, spec = config_mapping(repo_root)
    m = CueMapping(states, transitions, CUE_NAMES, spec)
    m.set_gain('g_decisive', 7.5)
    _, g = m.evaluate(cues(readiness=1.0, extension_left=1.0))
    assert g[states.index('offer_left')] == pytest.approx(7.5)
    with pytest.raises(MappingError, match='unknown gain'):
        m.set_gain('g_nope', 1.0)
    with pytest.raises(MappingError, match='finite'):
        m.set_gain('g_decisive', float('nan'))


def test_default_greediness_and_unmapped_bias():
    """States without an expression get the default greediness, edges without one bias 0."""
    m = CueMapping(['a', 'b'], [('a', 'b')], ['r'], {'greediness': {'b': '2 * r'},
                                                     'default_greediness': 0.5})
    b, g = m.evaluate({'r': 1.0})
    assert list(b) == [0.0] and list(g) == [0.5, 2.0]
