#!/usr/bin/env python3
"""Mutation testing of the safety-critical modules with cosmic-ray; writes a Markdown report.

Each target is one module (optionally some of its functions) and the fast unit tests that cover
it. The tracked sources are copied to ``build/mutation/tree`` and every mutant is applied there,
never to the working tree. Per target: ``cosmic-ray init``, then the mutants that cannot change
behaviour by construction are marked skipped (those inside type annotations, which
``from __future__ import annotations`` never evaluates, and those outside the target functions),
a baseline run of the tests, ``cosmic-ray exec``, and the results in
``build/mutation/report.md``: the score per module and every surviving mutant, marked
equivalent when ``docs/mutation.md`` lists it (by module, function, operator, column and source
line, so that a listed mutant stays matched when lines move).

Usage (``make mutation`` runs all targets in order)::

    .venv/bin/python scripts/mutation.py [TARGET ...] [--count] [--out build/mutation]

``--count`` only creates the sessions and prints the number of mutants and the baseline time
per target: the cost estimate. ``--survivors`` runs only the survivors of the finished sessions
again, against the current sources and tests (after a test was added for them); ``--resume``
runs the mutants an interrupted session has not run yet.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import math
import os
import pathlib
import re
import shlex
import shutil
import sqlite3
import subprocess
import sys
import time
from typing import Dict, List, Optional, Sequence, Tuple

REPO = pathlib.Path(__file__).resolve().parents[1]
EQUIVALENTS = REPO / 'docs' / 'mutation.md'

#: Replacements by bitwise and shift operators (and ``~``): on the float operands of these
#: modules they raise TypeError on the first execution of the line, so every test that runs the
#: line kills them; they are left out to halve the cost.
EXCLUDED_OPERATORS = (r'core/ReplaceBinaryOperator_\w+_(BitOr|BitAnd|BitXor|LShift|RShift)$',
                      r'core/ReplaceUnaryOperator_\w+_Invert$')


#: Wall seconds after which a mutant's test run counts as killed (a mutant that loops).
TIMEOUT = 120.0

#: The function name of a mutant outside every function (a module-level constant).
MODULE_LEVEL = '(module)'


@dataclasses.dataclass(frozen=True)
class Target:
    """One module under mutation: its path, the functions mutated (empty: all) and its tests."""

    name: str
    module: str
    tests: Tuple[str, ...]
    functions: Tuple[str, ...] = ()


def tests_of(path: str, *names: str) -> Tuple[str, ...]:
    """Return the pytest node ids of the tests ``test_<name>`` of one file, in this order."""
    return tuple(f'{path}::test_{name}' for name in names)


#: Smallest and most safety-critical first.
TARGETS: Tuple[Target, ...] = (
    Target('limits', 'handover_node/motion/limits.py',
           ('test/handover_node/motion/test_motion_limits.py', '-k',
            'nan_gaps[0] or nan_gaps[1] or first_tick or static_target or without_crossing '
            'or (jerk_limit and (0.001 or 0.002 or 0.004)) or (stops_at_each and 0.004) '
            'or (full_braking and 0.001) or feedforward or first_order'),
           ('_step1',)),
    Target('cues', 'handover_node/decision/cues.py',
           ('test/handover_node/decision/test_cues.py',),
           ('age', 'freshness', '_compute')),
    Target('mapping', 'handover_node/decision/mapping.py',
           ('test/handover_node/decision/test_mapping.py',),
           ('evaluate', '_range')),
    Target('interlock', 'handover_node/decision/handover_psm.py',
           tests_of('test/handover_node/decision/test_handover_psm.py',
                    # the refusal tests first: -x stops a mutant at its first failing test
                    'a_refusal_reads_the_contact_of_its_own_side',
                    'a_refusal_blocks_once_it_has_lasted_the_block_time',
                    'a_block_after_the_count_takes_the_handover_back',
                    'a_release_resumed_after_a_block_is_counted_again',
                    'a_refusal_shorter_than_the_block_time_is_not_a_block',
                    'a_refusal_with_the_hand_at_the_gripper_is_not_reversed',
                    'a_block_ends_on_the_tick_the_hand_is_back_at_the_gripper',
                    'a_contact_of_one_half_counts_as_the_hand_at_the_gripper',
                    'a_refusal_without_a_begun_release_changes_nothing',
                    'a_release_the_interlock_refuses_goes_back_to_the_offer',
                    'a_stale_contact_never_releases', 'contact_releases_and_goes_home_once',
                    'a_begun_release_completes_when_the_contact_ends',
                    'offer_waits_without_contact', 'stale_perception_aborts_the_reach'),
           ('set_release_refused', 'release_refused', '_check_blocked')),
    Target('controller_interlock', 'handover_node/motion/controller.py',
           tests_of('test/handover_node/motion/test_motion_controller.py',
                    # the fastest first
                    'hold_and_invalid_input',
                    'a_tick_or_hold_accepts_only_the_command_period',
                    'the_gripper_keeps_pace_with_the_clock_after_missed_ticks',
                    'fingers_that_follow_their_command_hold_no_object',
                    'fingers_pushed_apart_while_the_gripper_opens_or_is_open_are_no_grasp',
                    'components_under_min_weight_of_the_total_are_left_out',
                    'a_given_phase_velocity_moves_the_reference_along_its_primitive',
                    'an_object_as_wide_as_the_open_gripper_is_let_go_once_it_is_open',
                    'only_a_refused_opening_is_blocked_and_each_block_counts_once',
                    'a_closing_gripper_stopped_by_an_object_holds_it_before_the_command_closes',
                    'the_tempo_governor_slows_a_fast_reach_only_when_it_is_on',
                    'the_governor_bounds_the_acceleration_of_the_mixed_path',
                    'the_offer_goal_follows_the_hand_at_max_speed_times_the_tempo',
                    'an_unknown_finger_opening_holds_no_object',
                    'a_gripper_held_where_its_goal_is_is_not_blocked',
                    'a_hand_beyond_the_release_radius_is_refused',
                    'a_release_stopped_with_the_fingers_open_to_the_object_is_refused',
                    'a_robot_that_had_not_gone_far_follows_the_hand',
                    'an_opening_gripper_left_behind_is_not_a_refused_release',
                    'release_interlock_lets_a_hand_at_the_gripper_take_it',
                    'release_interlock_refuses_without_a_hand_and_says_so',
                    'a_hand_leaving_a_half_open_gripper_with_the_object_is_refused',
                    'a_release_radius_of_zero_turns_the_interlock_off',
                    'gripper_grasps_and_releases',
                    'the_interlock_lets_go_once_the_fingers_are_wider_than_the_object'),
           ('set_measured_gripper', 'holding_object', '_update_object', '_release_allowed',
            'tick', 'hold', '_rate_limit_gripper')),
    Target('controller_goal', 'handover_node/motion/controller.py',
           tests_of('test/handover_node/motion/test_motion_controller.py',
                    'the_hand_velocity_comes_from_its_perceived_positions_over_a_tenth_of_a_second',
                    'a_hand_moved_by_less_than_min_move_keeps_its_goal_and_a_lost_one_goes_back',
                    'the_second_hand_is_followed_whatever_the_first_does',
                    'a_goal_reaches_its_hand_exactly_and_moves_on_its_first_solve',
                    'a_goal_waits_for_a_hand_brought_towards_the_tcp',
                    'a_goal_follows_a_slow_or_far_hand_out_all_the_same',
                    'a_goal_behind_a_moving_hand_catches_up_at_catch_up_faster',
                    'the_first_offer_goal_comes_from_the_default_pose_at_max_speed',
                    'the_offer_goal_follows_the_hand_at_max_speed_times_the_tempo',
                    'offer_goal_holds_while_the_hand_is_not_offered',
                    'a_robot_half_way_to_the_offer_leads_and_its_offer_waits_for_the_hand',
                    'a_lead_ends_for_a_hand_further_than_lead_radius_or_after_lead_patience',
                    'offer_follows_moving_hand', 'unreachable_hand_goes_to_nearest_pose'),
           ('_track_hand', '_hand_velocity', '_wait_for', '_update_hands')),
    Target('stale_hold', 'handover_node/motion/stage.py',
           ('test/handover_node/motion/test_motion_stage.py',),
           ('age', '_stale_reason', 'tick', 'on_psm', 'on_joint_state', 'receive_hand',
            '_apply_hands')),
    Target('kernel', 'phase_state_machine/kernel.py',
           ('test/phase_state_machine/test_psm_dynamics.py',
            'test/phase_state_machine/test_psm_kernel_caches.py',
            *tests_of('test/phase_state_machine/test_psm_transition_timing.py',
                      'a_transition_takes_the_time_its_speed_parameters_predict'))),
)


def copy_tree(dest: pathlib.Path) -> None:
    """Copy the tracked files of the repository (as in the working tree) to ``dest``."""
    if dest.exists():
        shutil.rmtree(dest)
    files = subprocess.run(['git', 'ls-files', '-z'], cwd=REPO, check=True,
                           capture_output=True).stdout.decode().split('\0')
    for rel in filter(None, files):
        src = REPO / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def annotation_lines(source: str) -> List[Tuple[int, int, int, int]]:
    """Return the (line, col, end line, end col) spans of every type annotation in ``source``."""
    spans = []
    for node in ast.walk(ast.parse(source)):
        notes = []
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.returns:
            notes.append(node.returns)
        elif isinstance(node, ast.arg) and node.annotation is not None:
            notes.append(node.annotation)
        elif isinstance(node, ast.AnnAssign):
            notes.append(node.annotation)
        spans += [(n.lineno, n.col_offset, n.end_lineno, n.end_col_offset) for n in notes]
    return spans


def _inside(pos: Sequence[int], span: Tuple[int, int, int, int]) -> bool:
    """Tell whether a (line, col) position lies in a span."""
    return (span[0], span[1]) <= tuple(pos) < (span[2], span[3])


def skip_reason(target: Target, mutation, spans) -> Optional[str]:
    """Return why a mutant is not run (None: run it)."""
    if any(re.match(p, mutation.operator_name) for p in EXCLUDED_OPERATORS):
        return 'bitwise operator on floats'
    if any(_inside(mutation.start_pos, s) for s in spans):
        return 'type annotation'
    if target.functions and mutation.definition_name not in target.functions:
        return 'outside the target functions'
    return None


def write_config(target: Target, tree: pathlib.Path, path: pathlib.Path,
                 timeout: float) -> None:
    """Write the cosmic-ray configuration of ``target`` (tests run in ``tree``)."""
    command = [sys.executable, '-m', 'pytest', '-x', '-q', '-p', 'no:cacheprovider',
               '-o', 'addopts=', *target.tests]
    path.write_text(
        '[cosmic-ray]\n'
        f'module-path = "{tree / target.module}"\n'
        f'timeout = {timeout:.1f}\n'
        'excluded-modules = []\n'
        f'test-command = "{shlex.join(command)}"\n\n'
        '[cosmic-ray.distributor]\n'
        'name = "local"\n')


def cosmic_ray(*args: str, cwd: pathlib.Path) -> None:
    """Run one cosmic-ray command (niced) in ``cwd``; raise on failure."""
    exe = pathlib.Path(sys.executable).with_name('cosmic-ray')
    subprocess.run(['nice', '-n', '10', str(exe), *args], cwd=cwd, check=True)


def baseline_seconds(target: Target, tree: pathlib.Path) -> float:
    """Run the target's tests once on the unmutated tree; return their wall time (s)."""
    start = time.monotonic()
    proc = subprocess.run([sys.executable, '-m', 'pytest', '-x', '-q', '-p', 'no:cacheprovider',
                           '-o', 'addopts=', *target.tests], cwd=tree, capture_output=True,
                          text=True)
    if proc.returncode != 0:
        raise SystemExit(f'{target.name}: the tests fail without a mutant:\n{proc.stdout}')
    return time.monotonic() - start


def execute(target: Target, tree: pathlib.Path, out: pathlib.Path,
            session: pathlib.Path) -> float:
    """Run the pending mutants of a session with the target's tests; return its total time (s).

    The total adds up every run of the session (``<target>.seconds``).
    """
    config = out / f'{target.name}.toml'
    write_config(target, tree, config, timeout=TIMEOUT)
    start = time.monotonic()
    cosmic_ray('exec', str(config), str(session), cwd=tree)
    timing = out / f'{target.name}.seconds'
    total = time.monotonic() - start + (float(timing.read_text()) if timing.exists() else 0.0)
    timing.write_text(f'{total:.1f}\n')
    return total


def prepare(target: Target, tree: pathlib.Path, out: pathlib.Path) -> Tuple[pathlib.Path, int]:
    """Create the session of ``target`` with its skips; return (session path, mutants to run)."""
    from cosmic_ray.work_db import use_db, WorkDB
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    config, session = out / f'{target.name}.toml', out / f'{target.name}.sqlite'
    session.unlink(missing_ok=True)
    write_config(target, tree, config, timeout=TIMEOUT)
    cosmic_ray('init', str(config), str(session), cwd=tree)
    spans = annotation_lines((tree / target.module).read_text())
    to_run = 0
    with use_db(str(session), WorkDB.Mode.open) as db:
        for item in list(db.pending_work_items):
            reason = skip_reason(target, item.mutations[0], spans)
            if reason is None:
                to_run += 1
            else:
                db.set_result(item.job_id, WorkResult(worker_outcome=WorkerOutcome.SKIPPED,
                                                      output=reason))
    return session, to_run


def reopen_survivors(session: pathlib.Path) -> int:
    """Make the survivors of a session pending again; return how many."""
    with sqlite3.connect(session) as db:
        return db.execute("DELETE FROM work_results WHERE test_outcome = 'SURVIVED'").rowcount


def equivalents() -> Dict[Tuple[str, str, str, str, str], str]:
    """Return the mutants judged equivalent in docs/mutation.md: key -> reason.

    The key is (module, function, operator, column, source line), from the table rows
    ``| `module` | function | operator | column | `source line` | reason |``; the column counts
    from the first character of the stripped line, and the function of a module-level line
    is :data:`MODULE_LEVEL`.
    """
    table = {}
    if not EQUIVALENTS.exists():
        return table
    for line in EQUIVALENTS.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if len(cells) == 6 and cells[4].startswith('`') and cells[4].endswith('`'):
            key = (cells[0].strip('`'), cells[1], cells[2], cells[3], cells[4][1:-1].strip())
            table[key] = cells[5]
    return table


def results(target: Target, session: pathlib.Path, tree: pathlib.Path) -> dict:
    """Return the counts and the survivors of one finished session.

    The survivors' source lines are read from ``tree``, the copy the mutants were applied to
    (the working tree may have moved on since).
    """
    from cosmic_ray.work_db import use_db, WorkDB
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    source = (tree / target.module).read_text().splitlines()
    known = equivalents()
    counts = dict.fromkeys(('mutants', 'skipped', 'killed', 'survived', 'incompetent',
                            'pending', 'equivalent'), 0)
    survivors = []
    with use_db(str(session), WorkDB.Mode.open) as db:
        done = dict(db.results)
        for item in db.work_items:
            counts['mutants'] += 1
            result = done.get(item.job_id)
            m = item.mutations[0]
            if result is None:
                counts['pending'] += 1
            elif result.worker_outcome == WorkerOutcome.SKIPPED:
                counts['skipped'] += 1
            elif result.test_outcome == TestOutcome.SURVIVED:
                counts['survived'] += 1
                raw = source[m.start_pos[0] - 1]
                line = raw.strip()
                col = str(m.start_pos[1] - (len(raw) - len(raw.lstrip())))
                func = m.definition_name or MODULE_LEVEL
                reason = known.get((target.module, func, m.operator_name, col, line))
                counts['equivalent'] += reason is not None
                survivors.append((m.start_pos[0], func, m.operator_name, col, line, reason))
            elif result.test_outcome == TestOutcome.INCOMPETENT:
                counts['incompetent'] += 1
            else:
                counts['killed'] += 1
    run = counts['killed'] + counts['survived']
    counts['score'] = (counts['killed'] + counts['equivalent']) / run if run else float('nan')
    return {'counts': counts, 'survivors': sorted(survivors)}


def write_report(out: pathlib.Path, rows: List[Tuple[Target, dict, float]]) -> pathlib.Path:
    """Write ``report.md`` with the score per module and every surviving mutant."""
    lines = ['# Mutation testing report', '',
             'Score = (killed + surviving mutants listed as equivalent in docs/mutation.md) / '
             '(killed + survived); skipped: annotations, bitwise operators, other functions; '
             'incompetent: the mutant does not import.', '',
             '| target | module | mutants | skipped | run | killed | survived | equivalent '
             '| incompetent | pending | score | wall time (s) |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for target, res, seconds in rows:
        c = res['counts']
        lines.append(f"| {target.name} | `{target.module}` | {c['mutants']} | {c['skipped']} | "
                     f"{c['killed'] + c['survived']} | {c['killed']} | {c['survived']} | "
                     f"{c['equivalent']} | {c['incompetent']} | {c['pending']} | "
                     f"{100 * c['score']:.1f} % | {seconds:.0f} |")
    for target, res, _ in rows:
        lines += ['', f'## Survivors: {target.name} (`{target.module}`)', '']
        if not res['survivors']:
            lines.append('None.')
            continue
        lines += ['| line | function | operator | column | source | equivalent |',
                  '|---|---|---|---|---|---|']
        for line_no, fn, op, col, text, reason in res['survivors']:
            lines.append(f'| {line_no} | {fn} | {op} | {col} | `{text}` | '
                         f'{reason or "**no: not killed by a test**"} |')
    path = out / 'report.md'
    path.write_text('\n'.join(lines) + '\n')
    return path


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the selected targets (all by default) and write the report."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('targets', nargs='*',
                        help=f'targets to run (default: all, in order): '
                             f'{", ".join(t.name for t in TARGETS)}')
    parser.add_argument('--count', action='store_true',
                        help='only count the mutants and time the baseline')
    parser.add_argument('--survivors', action='store_true',
                        help='run the survivors of the sessions in --out again')
    parser.add_argument('--resume', action='store_true',
                        help='run the pending mutants of the sessions in --out (an interrupted '
                             'run)')
    parser.add_argument('--report-only', action='store_true',
                        help='rewrite the report from the sessions already in --out')
    parser.add_argument('--out', type=pathlib.Path, default=REPO / 'build' / 'mutation')
    args = parser.parse_args(argv)
    unknown = set(args.targets) - {t.name for t in TARGETS}
    if unknown:
        parser.error(f'unknown targets: {", ".join(sorted(unknown))}')
    chosen = [t for t in TARGETS if not args.targets or t.name in args.targets]
    out = args.out.resolve()
    tree = out / 'tree'
    out.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        copy_tree(tree)
    os.environ['PYTHONPATH'] = str(tree)
    # the selections need none of the installed pytest plugins: 0.3 s less per mutant
    os.environ['PYTEST_DISABLE_PLUGIN_AUTOLOAD'] = '1'
    os.environ.setdefault('MUJOCO_GL', 'egl')
    rows = []
    for target in chosen:
        session = out / f'{target.name}.sqlite'
        seconds = 0.0
        if (args.survivors or args.resume) and session.exists():
            if args.survivors:
                print(f'{target.name}: {reopen_survivors(session)} survivors to run again',
                      flush=True)
            seconds = execute(target, tree, out, session)
        elif args.survivors or args.resume:
            continue
        elif not args.report_only:
            session, to_run = prepare(target, tree, out)
            base = baseline_seconds(target, tree)
            print(f'{target.name}: {to_run} mutants to run, baseline {base:.1f} s, at most '
                  f'{to_run * base / 60:.0f} min', flush=True)
            if args.count:
                continue
            (out / f'{target.name}.seconds').unlink(missing_ok=True)
            seconds = execute(target, tree, out, session)
        elif not session.exists():
            continue
        else:
            timing = out / f'{target.name}.seconds'
            seconds = float(timing.read_text()) if timing.exists() else math.nan
        rows.append((target, results(target, session, tree), seconds))
        print(f'{target.name}: {rows[-1][1]["counts"]}', flush=True)
        write_report(out, rows)
    if rows:
        print(f'report: {write_report(out, rows)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
