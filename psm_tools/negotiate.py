"""`psm-handover-negotiate`: a seeded population of reactive persons against four robots.

Each person is a ``person.model: reactive`` scenario (:mod:`sim_bridge.reactive_person`) drawn
from the seed: a role (leader, follower, undecided), a preference, its firmness, reaction and
hand-motion times, reach, patience, a chance to change its mind, and where it stands. Every
person meets every behaviour, in lock step (:mod:`psm_tools.lockstep`), in parallel jobs:

- ``psm_decisive``: the PSM with ``gains.decisiveness`` 1 (it leads to its preferred hand);
- ``psm_hesitant``: the PSM with ``gains.decisiveness`` 0 (it creeps and follows);
- ``fsm``: the discrete baseline that waits for a definite cue;
- ``fsm_timeout``: the discrete baseline that commits to its preferred hand after a timeout.

All four prefer the person's right (``gains.preference`` 1). Per run it measures the outcome,
the times from "ready" (the person sees the robot hold the object) to the transfer and to
agreement (the robot's and the person's hands agree from then on), conflicts (both committed
to different hands), the robot's legibility (the time until the observer is 80 % sure of the
robot's final hand, and Dragan's legibility integral), who moved to meet whom, path length,
jerk and limit ratios. It writes ``negotiation.json``, ``negotiation.md`` (a table by role and
behaviour) and box plots::

    psm-handover-negotiate --persons 200 --jobs 2 --out results/negotiation
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import pathlib
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

__all__ = ['BEHAVIOURS', 'ROBOTS', 'draw_person', 'draw_population', 'robot_hand',
           'person_hand', 'agreement_time', 'conflicts', 'run_person', 'summary_rows',
           'summary_table', 'main']

#: The lean towards the preferred hand while the person shows none (``gains.b_lead``; 0 in
#: ``config/handover.yaml``, so that the scripted suite's robot does not lead).
LEAD = {'gains.b_lead': 0.004}
#: behaviour -> (psm_node behaviour, psm_node gains)
ROBOTS = {
    'psm_decisive': ('psm', {'gains.decisiveness': 1.0, **LEAD}),
    'psm_hesitant': ('psm', {'gains.decisiveness': 0.0, **LEAD}),
    'fsm': ('fsm', dict(LEAD)),
    'fsm_timeout': ('fsm_timeout', dict(LEAD)),
}
BEHAVIOURS = tuple(ROBOTS)
ROLES = ('leader', 'follower', 'undecided')
#: s of simulated time: a run ends this long after the transfer, or at the timeout
AFTER_TRANSFER = 0.5
TIMEOUT = 18.0
#: the robot is committed to a hand once its reach there is past half-way (or done)
COMMITTED = 0.5
#: the robot heads to a hand once its reach there has begun
HEADING = 0.05


def draw_person(seed: int):
    """Return the reactive scenario of person ``seed`` of the population (deterministic).

    Reaction time ~ N(0.3, 0.07) s in [0.15, 0.6], hand motion ~ N(1.0, 0.2) s in [0.6, 1.6],
    reach U(0.8, 1), torso 1.0-1.2 m ahead and +-0.1 m aside; patience U(4, 8) s for a
    follower, U(1.5, 3.5) s for an undecided person; change of mind with probability 0.1.
    """
    from sim_bridge.scenario import scenario_from_dict
    rng = np.random.default_rng([seed, 14])
    role = ROLES[seed % len(ROLES)]
    patience = {'leader': 3.0, 'follower': float(rng.uniform(4.0, 8.0)),
                'undecided': float(rng.uniform(1.5, 3.5))}[role]
    profile = {
        'role': role,
        'preference': ('left', 'right', 'none')[int(rng.integers(3))],
        'firmness': round(float(rng.uniform(0.0, 1.0)), 3),
        'reaction_time': round(float(np.clip(rng.normal(0.3, 0.07), 0.15, 0.6)), 3),
        'motion_time': round(float(np.clip(rng.normal(1.0, 0.2), 0.6, 1.6)), 3),
        'reach': round(float(rng.uniform(0.8, 1.0)), 3),
        'patience': round(patience, 3),
        'change_of_mind': 0.1,
    }
    start = {'x': round(float(rng.uniform(1.0, 1.2)), 3),
             'y': round(float(rng.uniform(-0.1, 0.1)), 3), 'yaw': math.pi}
    return scenario_from_dict({'name': f'person_{seed:04d}', 'duration': TIMEOUT, 'seed': seed,
                               'person': {'start': start, 'model': 'reactive',
                                          'profile': profile}})


def draw_population(n: int, first: int = 0) -> list:
    """Return the scenarios of persons ``first`` .. ``first + n - 1``."""
    return [draw_person(seed) for seed in range(first, first + n)]


def _reach(log, side: str) -> np.ndarray:
    """Return how far the robot has gone to the offer of ``side``, shape (T,), in [0, 1].

    The reach's phase weighted by its activation, the offer state's activation, the release
    from it, and the retraction from it weighted by the phase still to go.
    """
    edges, names = log.edge_names, log.state_names

    def edge(name: str, phase) -> np.ndarray:
        k = edges.index(name)
        return log.edge_act[:, k] * phase(log.edge_phase[:, k])
    return (edge(f'holding->offer_{side}', lambda p: p)
            + log.state_act[:, names.index(f'offer_{side}')]
            + edge(f'offer_{side}->home', lambda p: 1.0)
            + edge(f'offer_{side}->holding', lambda p: 1.0 - p))


def robot_hand(log, level: float) -> np.ndarray:
    """Return the hand the robot has gone to past ``level`` at each tick ('' for none)."""
    left, right = _reach(log, 'left'), _reach(log, 'right')
    out = np.full(log.t.size, '', dtype=object)
    out[(left >= level) & (left > right)] = 'left'
    out[(right >= level) & (right >= left)] = 'right'
    return out


def person_hand(t: np.ndarray, decisions: Sequence) -> np.ndarray:
    """Return the hand the person offers at each time of ``t`` ('' before its first decision)."""
    out = np.full(np.asarray(t).size, '', dtype=object)
    for d in decisions:
        out[np.asarray(t) >= d.t] = d.hand
    return out


def agreement_time(t: np.ndarray, robot: np.ndarray, person: np.ndarray) -> Optional[float]:
    """Return the first time from which robot and person name the same hand to the end."""
    agree = (robot == person) & (robot != '')
    if agree.size == 0 or not agree[-1]:
        return None
    disagree = np.flatnonzero(~agree)
    return float(t[0] if disagree.size == 0 else t[disagree[-1] + 1])


def conflicts(robot: np.ndarray, person: np.ndarray) -> int:
    """Return how often both became committed to different hands (onsets of a conflict)."""
    conflict = (robot != '') & (person != '') & (robot != person)
    return int(np.count_nonzero(conflict[1:] & ~conflict[:-1]) + (1 if conflict[:1].any() else 0))


def _job(args: Tuple[int, str]) -> dict:
    """Run person ``seed`` against ``behaviour``; return its record."""
    seed, behaviour = args
    return run_person(seed, behaviour)


def run_person(seed: int, behaviour: str) -> dict:
    """Run person ``seed`` of the population against ``behaviour``; return the run's record."""
    from psm_tools.analysis import handover_time
    from psm_tools.lockstep import run_scenario
    from sim_bridge.observer import legibility, time_to_belief
    from sim_bridge.reactive_person import HANDS, PALM_BELOW_GRIPPER
    from sim_bridge.system import SystemConfig
    scenario = draw_person(seed)
    mode, gains = ROBOTS[behaviour]
    wall = time.perf_counter()
    result = run_scenario(scenario, mode, config=SystemConfig(psm_node=dict(gains)),
                          counterfactual=False, stop_after=AFTER_TRANSFER)
    log, person, m = result.log, result.person, result.metrics
    record = {'person': seed, 'behaviour': behaviour, 'role': scenario.profile.role,
              'profile': dataclasses.asdict(scenario.profile), 'outcome': m['outcome'],
              'decisions': [dataclasses.astuple(d) for d in person.decisions],
              'path_length_m': m['path_length_m'], 'jerk_integral': m['jerk_integral'],
              'limit_ratio': m['limit_ratio'], 'wall_s': round(time.perf_counter() - wall, 1)}
    ready = person.ready_at
    transfer = handover_time(log.events)
    record['ready_s'] = ready
    record['transfer_from_ready_s'] = None if ready is None or transfer is None \
        else transfer - ready
    end = log.t.size if transfer is None else int(np.searchsorted(log.t, transfer))
    window = slice(int(np.searchsorted(log.t, ready)) if ready is not None else 0, end)
    t = log.t[window]
    robot = robot_hand(log, HEADING)[window]
    hand = person_hand(t, person.decisions)
    agreed = agreement_time(t, robot, hand) if transfer is not None else None
    record['agreement_from_ready_s'] = None if agreed is None else agreed - ready
    record['conflicts'] = conflicts(robot_hand(log, COMMITTED)[window], hand)
    final = m['outcome'] if m['outcome'] in HANDS else None
    record.update(legibility=None, legible_after_s=None, hand_moved_to_gripper_m=None,
                  gripper_moved_after_hand_out_m=None)
    if final is not None and t.size > 1:
        goals = np.array([person.goals(float(t[0]))[h] for h in HANDS])
        target = HANDS.index(final)
        path = log.ee[window]
        beta = scenario.profile.rationality
        record['legibility'] = legibility(t, path, goals, target, beta)
        record['legible_after_s'] = time_to_belief(t, path, goals, target, beta, 0.8)
        out_at = max(d.t for d in person.decisions if d.hand == final) \
            + scenario.profile.motion_time
        after = log.ee[int(np.searchsorted(log.t, out_at)):end]
        record['gripper_moved_after_hand_out_m'] = float(
            np.linalg.norm(np.diff(after, axis=0), axis=1).sum()) if len(after) > 1 else 0.0
        held_out = goals[target] - np.array([0.0, 0.0, PALM_BELOW_GRIPPER])
        record['hand_moved_to_gripper_m'] = float(np.linalg.norm(
            log.hands[final][min(end, log.t.size - 1)] - held_out))
    return record


def _median(values: List[Optional[float]]) -> Optional[float]:
    """Return the median of the values that are not None, or None."""
    vals = [v for v in values if v is not None]
    return float(np.median(vals)) if vals else None


def summary_rows(records: Sequence[dict]) -> List[dict]:
    """Return one summary row per (role, behaviour), and per behaviour over all roles."""
    groups: Dict[Tuple[str, str], List[dict]] = {}
    for r in records:
        groups.setdefault((r['role'], r['behaviour']), []).append(r)
        groups.setdefault(('all', r['behaviour']), []).append(r)
    rows = []
    order = {b: k for k, b in enumerate(BEHAVIOURS)}
    for (role, behaviour), rs in sorted(groups.items(),
                                        key=lambda kv: (kv[0][0] == 'all', kv[0][0],
                                                        order[kv[0][1]])):
        ok = [r for r in rs if r['outcome'] in ('left', 'right')]
        limits = [max(r['limit_ratio'].values()) for r in rs]
        rows.append({
            'role': role, 'behaviour': behaviour, 'n': len(rs),
            'success_%': 100.0 * len(ok) / len(rs),
            'dropped': sum(r['outcome'] == 'dropped' for r in rs),
            'transfer_s': _median([r['transfer_from_ready_s'] for r in ok]),
            'agreement_s': _median([r['agreement_from_ready_s'] for r in ok]),
            'conflicts': float(np.mean([r['conflicts'] for r in rs])),
            'legible_after_s': _median([r['legible_after_s'] for r in ok]),
            'legibility': _median([r['legibility'] for r in ok]),
            'hand_to_gripper_m': _median([r['hand_moved_to_gripper_m'] for r in ok]),
            'gripper_after_hand_m': _median([r['gripper_moved_after_hand_out_m'] for r in ok]),
            'path_m': _median([r['path_length_m'] for r in rs]),
            'jerk': _median([r['jerk_integral'] for r in rs]),
            'max_limit_ratio': max(limits),
        })
    return rows


def summary_table(rows: Sequence[dict]) -> str:
    """Return the markdown table of :func:`summary_rows` (medians; conflicts: the mean)."""
    from psm_tools.evaluate import format_cell
    columns = list(rows[0]) if rows else []
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + '---|' * len(columns)]
    for row in rows:
        lines.append('| ' + ' | '.join(format_cell(row[c]) for c in columns) + ' |')
    return '\n'.join(lines)


def _figures(records: Sequence[dict], out: pathlib.Path) -> List[pathlib.Path]:
    """Write box plots of the transfer and agreement times by role and behaviour."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    paths = []
    for key, label in (('transfer_from_ready_s', 'ready to transfer (s)'),
                       ('agreement_from_ready_s', 'ready to agreement (s)'),
                       ('legible_after_s', 'ready to 80 % legible (s)')):
        fig, axes = plt.subplots(1, len(ROLES), figsize=(12, 3.8), sharey=True)
        for ax, role in zip(axes, ROLES):
            data = [[r[key] for r in records if r['role'] == role and r['behaviour'] == b
                     and r[key] is not None] for b in BEHAVIOURS]
            ax.boxplot([d if d else [math.nan] for d in data], showfliers=True)
            ax.set_xticks(range(1, len(BEHAVIOURS) + 1), BEHAVIOURS, rotation=20, fontsize=8)
            ax.set_title(role)
            ax.grid(axis='y', alpha=0.3)
        axes[0].set_ylabel(label)
        fig.tight_layout()
        path = out / f'negotiation_{key.split("_from")[0].replace("_after_s", "")}.png'
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def _bar(done: int, total: int, started: float) -> str:
    """Return a one-line progress bar with the elapsed time and an estimate of the rest."""
    width = 30
    filled = int(round(width * done / total)) if total else width
    elapsed = time.monotonic() - started
    rest = elapsed / done * (total - done) if done else math.nan
    eta = '?' if math.isnan(rest) else f'{rest / 60:.0f} min'
    return f'[{"#" * filled}{"." * (width - filled)}] {done}/{total} runs, ' \
        f'{elapsed / 60:.0f} min, {eta} left'


def run_population(persons: int, jobs: int, out: pathlib.Path, first: int = 0,
                   behaviours: Sequence[str] = BEHAVIOURS, quiet: bool = False) -> List[dict]:
    """Run persons ``first`` .. ``first + persons - 1`` against ``behaviours``; write results."""
    out.mkdir(parents=True, exist_ok=True)
    work = [(seed, b) for seed in range(first, first + persons) for b in behaviours]
    records = []
    started = time.monotonic()
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for k, record in enumerate(pool.map(_job, work), 1):
            records.append(record)
            with open(out / 'negotiation.jsonl', 'a') as fh:
                fh.write(json.dumps(record) + '\n')
            if not quiet:
                print(f'\r{_bar(k, len(work), started)}', end='', file=sys.stderr, flush=True)
    if not quiet:
        print(file=sys.stderr)
    write_results(records, out)
    return records


def write_results(records: Sequence[dict], out: pathlib.Path) -> str:
    """Write ``negotiation.json``, ``negotiation.md`` and the figures; return the table."""
    (out / 'negotiation.json').write_text(json.dumps(list(records), indent=1))
    table = summary_table(summary_rows(records))
    (out / 'negotiation.md').write_text(table + '\n')
    _figures(records, out)
    return table


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line tool; return the exit code."""
    parser = argparse.ArgumentParser(prog='psm-handover-negotiate',
                                     description=__doc__.split('\n')[0])
    parser.add_argument('--persons', type=int, default=200, help='population size')
    parser.add_argument('--first', type=int, default=0, help='seed of the first person')
    parser.add_argument('--jobs', type=int, default=max(1, min(2, os.cpu_count() or 1)),
                        help='parallel runs')
    parser.add_argument('--behaviours', nargs='+', choices=BEHAVIOURS, default=BEHAVIOURS)
    parser.add_argument('--out', default='results/negotiation', help='output folder')
    parser.add_argument('--from-jsonl', metavar='FILE',
                        help='only tabulate the records of an earlier run (negotiation.jsonl)')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    if args.from_jsonl:
        lines = pathlib.Path(args.from_jsonl).read_text().splitlines()
        out.mkdir(parents=True, exist_ok=True)
        print(write_results([json.loads(line) for line in lines if line.strip()], out))
        return 0
    if args.persons < 1:
        parser.error('--persons: at least 1')
    records = run_population(args.persons, args.jobs, out, args.first, args.behaviours,
                             args.quiet)
    print(summary_table(summary_rows(records)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
