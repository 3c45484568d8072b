"""`psm-fault-suite`: one fault per run of the whole system over DDS, and invariants from its bag.

Every run is the ``left_hand`` scenario as ``make demo`` runs it (all nodes over DDS on
``/clock``, recorded), but with the clock running free (no lockstep, ``--rtf``, 0.5 by default):
while a node is killed or frozen the simulated robot goes on, as a real one would. One fault is
injected when the handover reaches a moment, read from ``/psm/state``:

- ``before_grasp``: ``home->at_object`` dominant (on the way to the object);
- ``mid_reach``: 0.3 s after ``holding->offer_left`` becomes dominant;
- ``at_offer``: ``holding->offer_left`` dominant at a phase of 0.8 or more, or ``offer_left``
  dominant, whichever is seen first (the object arriving at the hand: with the hand already
  there, the release may follow the reach before ``offer_left`` ever dominates);
- ``release``: ``offer_left->home`` dominant (the gripper opening at the hand).

The faults (:data:`FAULTS`): ``kill:<node>`` (SIGKILL and an immediate restart with the same
command line, as a launch file's ``respawn``), ``freeze:<node>:<s>`` (SIGSTOP, SIGCONT after
``s`` wall seconds), ``perception:<s>`` (the person's poses stop for ``s`` simulated seconds),
``conflict``, ``clock_back``, ``clock_forward``, ``storm``, ``fuzz`` and ``params`` (the
injectors of :mod:`psm_tools.fault_inject`), and ``recorder:SIGINT|SIGTERM``. The invariants
are those of :mod:`psm_tools.fault_check`. An undisturbed run first gives the handover time
that each run's delay is measured against.

The nodes talk over the DDS transport ``--transport`` (Fast DDS's ``FASTDDS_BUILTIN_TRANSPORTS``;
``UDPv4`` by default, as the launch file runs them: a process stopped and resumed can cut a
shared-memory path for good, see docs/faults.md).

    psm-fault-suite --out results/faults [--faults kill:psm_node fuzz ...]
        [--moments mid_reach ...] [--rtf 0.5] [--transport UDPv4] [--docs docs/faults.md]
        [--resume]
    psm-fault-suite --join results/faults results/faults-mid --docs docs/faults.md

Writes ``faults.json`` into ``--out`` after every run (``complete`` false until the last), and
``faults.md`` (the table) at the end, the bags and logs beside, and the table into the generated
``faults`` block of each ``--docs`` file. A run that fails to run at all (a node that does not
start) is recorded as such, with the error, and the suite goes on. ``--resume`` keeps the runs
an interrupted pass of the same ``--out`` and transport has recorded and runs only the rest.
``--join`` runs nothing: it makes one table of the ``faults.json`` of earlier passes, each
pass's delays against its own undisturbed run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pathlib
import signal
import sys
import time
from typing import Dict, List, Optional, Sequence, Tuple

from handover_node import interfaces as topics
from psm_tools.bagio import read_recorded
from psm_tools.bringup import Bringup, DEFAULT_TRANSPORT, set_sim_paused, TRANSPORTS
from psm_tools.fault_check import RunRecord, check_run
from psm_tools.fault_inject import ARMED, KINDS
from psm_tools.procs import NodeProcess, python_module_cmd
from psm_tools.report import replace_blocks

__all__ = ['FAULTS', 'MOMENTS', 'FaultRun', 'run_fault', 'join_tables',
           'build_parser', 'main']

SCENARIO = 'left_hand'
NODES = ('psm_node', 'handover_controller', 'human_sim', 'sim_bridge')
FAULTS = ([f'kill:{n}' for n in NODES]
          + [f'freeze:{n}:{s}' for n in ('psm_node', 'handover_controller', 'sim_bridge')
             for s in ('0.5', '3')]
          + ['perception:0.2', 'perception:1', 'perception:5', 'conflict', 'clock_back',
             'clock_forward', 'storm', 'fuzz', 'params', 'recorder:SIGINT', 'recorder:SIGTERM'])
#: moment -> ({dominant name of /psm/state: the least phase that starts it}, delay in sim s)
MOMENTS = {'before_grasp': ({'home->at_object': 0.0}, 0.0),
           'mid_reach': ({'holding->offer_left': 0.0}, 0.3),
           'at_offer': ({'holding->offer_left': 0.8, 'offer_left': 0.0}, 0.0),
           'release': ({'offer_left->home': 0.0}, 0.0)}
#: simulated seconds the run goes on after the fault ends
AFTER = 6.0
#: the latest simulated time a moment is waited for
MOMENT_DEADLINE = 14.0
#: every run lasts at least this long (s of sim time; the undisturbed handover is at about 9-11)
RUN_END = 16.0


@dataclasses.dataclass
class FaultRun:
    """One fault at one moment: when, the invariants, what the robot did."""

    fault: str
    moment: str
    t_fault: Optional[float]
    invariants: Dict[str, list]
    outcome: str
    t_handover: Optional[float]
    path: List[str]
    note: str = ''

    @property
    def held(self) -> bool:
        """Tell whether every invariant held."""
        return self.t_fault is not None and all(h for h, _ in self.invariants.values())


def _state_of(message: str) -> str:
    """Return the dominant name of a /psm/state text (``'state holding 0.99'`` -> holding)."""
    parts = message.split()
    return parts[1] if len(parts) > 1 else message


def _phase_of(message: str) -> float:
    """Return the phase of a /psm/state text (0 for a state, which has none)."""
    for part in message.split():
        if part.startswith('phase='):
            return float(part[len('phase='):])
    return 0.0


def _starts(moment: str, message: str) -> bool:
    """Tell whether a /psm/state text starts ``moment`` (before its delay)."""
    least = MOMENTS[moment][0].get(_state_of(message))
    return least is not None and _phase_of(message) >= least


#: seconds an injector's process is given to start and join the ROS graph (see :func:`_arm`)
ARM_TIMEOUT = 60.0
#: wall seconds each injector injects for (1 s unless named)
INJECT_SECONDS = {'conflict': 2.0, 'storm': 2.0, 'fuzz': 3.0}


def _injector_kind(fault: str) -> Optional[str]:
    """Return the :mod:`psm_tools.fault_inject` kind of ``fault`` (None if not one of them)."""
    kind = fault.partition(':')[0]
    return kind if kind in KINDS else None


def _arm(kind: str) -> NodeProcess:
    """Start the injector ``kind`` armed and wait until it waits for its signal."""
    injector = NodeProcess(python_module_cmd(
        'psm_tools.fault_inject', kind, '--seconds', str(INJECT_SECONDS.get(kind, 1.0)),
        '--armed'), name=f'fault_{kind}')
    if not injector.wait_for_output(ARMED, timeout=ARM_TIMEOUT):
        injector.stop()
        raise RuntimeError(f'fault injector {kind} did not arm:\n{injector.output}')
    return injector


def _inject(system: Bringup, fault: str, t: float, rtf: float, record: RunRecord,
            restarted: list, injector: Optional[NodeProcess] = None) -> float:
    """Inject ``fault`` into the running system at sim time ``t``; return when it ended (sim).

    A restarted process is appended to ``restarted`` as ``(name, t, process)``; ``injector`` is
    the armed process of a :mod:`psm_tools.fault_inject` fault (:func:`_arm`).
    """
    kind, _, arg = fault.partition(':')
    procs = {p.name: p for p in system.procs}
    if kind == 'kill':
        restarted.append((arg, t, system.respawn(arg)))
        if arg == 'sim_bridge' and system.record:
            set_sim_paused(False)  # a respawned bridge starts paused, as the first one did
        return t
    if kind == 'freeze':
        name, _, seconds = arg.partition(':')
        os.killpg(procs[name].pid, signal.SIGSTOP)
        time.sleep(float(seconds))
        os.killpg(procs[name].pid, signal.SIGCONT)
        return t + float(seconds) * rtf
    if kind == 'perception':
        person = procs['human_sim']
        os.killpg(person.pid, signal.SIGSTOP)
        try:
            end = system.run(t + float(arg))
        finally:
            os.killpg(person.pid, signal.SIGCONT)
        return end
    if kind == 'recorder':
        recorder = procs['recorder']
        os.killpg(recorder.pid, getattr(signal, arg))
        code = recorder.wait(30.0)
        record.exit_codes['recorder'] = code
        record.recorder_signalled = True
        system.procs.remove(recorder)
        return t
    seconds = INJECT_SECONDS.get(kind, 1.0)
    os.kill(injector.pid, signal.SIGUSR1)
    code = injector.wait(120.0)
    if kind == 'params':
        summary = injector.lines[-1] if injector.lines else 'params: no output'
        record.extra['params'] = (code == 0 and summary.endswith(' 0 accepted'),
                                  summary.replace('params: ', 'bad set requests: '))
    if code != 0:
        raise RuntimeError(f'fault injector {kind} exited with {code}:\n{injector.output}')
    return t + seconds * rtf


def _summary(bag: pathlib.Path, t_fault: float) -> tuple:
    """Return (outcome, handover time, the dominant states from the fault on) of a bag."""
    msgs = read_recorded(bag, [topics.EVENTS, topics.STATE])  # as received (see fault_check)
    events = [(t * 1e-9, m.data) for top, t, m in msgs if top == topics.EVENTS]
    resets = [k for k, (_, e) in enumerate(events) if e == topics.EVENT_RESET]
    events = events[resets[-1]:] if resets else events  # the world since its last reset
    hands = [(t, e.split(':', 1)[1]) for t, e in events if e.startswith(topics.EVENT_HANDED_OVER)]
    if topics.EVENT_DROPPED in [e for _, e in events]:
        outcome = 'dropped'
    elif hands:
        outcome = f'handed over {hands[0][1]}'
    elif topics.EVENT_GRASPED in [e for _, e in events]:
        outcome = 'held'
    else:
        outcome = 'no grasp'
    path: List[str] = []
    for top, t, m in msgs:
        if top == topics.STATE and t * 1e-9 >= t_fault - 0.05:
            name = _state_of(m.data)
            if '->' not in name and (not path or path[-1] != name):
                path.append(name)
    return outcome, (hands[0][0] if hands else None), path


def run_fault(fault: str, moment: str, out: pathlib.Path, rtf: float = 0.5,
              transport: str = DEFAULT_TRANSPORT) -> FaultRun:
    """Run the scenario with ``fault`` at ``moment`` on a DDS transport; return the checked run."""
    run_dir = out / f'{fault.replace(":", "_")}@{moment}'
    record = RunRecord(bag=run_dir / 'bag', exit_codes={})
    t_fault = None
    note = ''
    restarted: list = []
    kind = _injector_kind(fault)
    injector = _arm(kind) if kind else None  # before the clock runs: the moment is not missed
    with Bringup(run_dir, SCENARIO, real_time_factor=rtf, transport=transport) as system:
        system.start()
        delay = MOMENTS[moment][1]
        if fault != 'none':
            seen: Dict[str, float] = {}

            def reached(t: float, state: str) -> bool:
                if moment not in seen and t > 0.0 and _starts(moment, state):
                    seen[moment] = t
                return moment in seen and t >= seen[moment] + delay
            t_now = system.run(MOMENT_DEADLINE, until=reached)
            if moment in seen:
                t_fault = t_now
                try:
                    end = _inject(system, fault, t_fault, rtf, record, restarted, injector)
                except RuntimeError as exc:
                    note = str(exc).splitlines()[0]
                    end = t_fault
            else:
                note = f'{moment} not reached before {MOMENT_DEADLINE:g} s'
                end = t_now
        else:
            end, t_fault = 0.0, 0.0
        t_end = max(end + AFTER, RUN_END)
        try:
            system.run(t_end)
        except RuntimeError as exc:
            note = note or str(exc).splitlines()[0]
        record.exit_codes.update(system.stop())
    if injector is not None and injector.running():  # the moment never came
        injector.stop()
    record.restarts = [(n, t, proc.output) for n, t, proc in restarted]
    invariants = {k: list(v) for k, v in check_run(record, t_end).items()}
    outcome, t_handover, path = _summary(record.bag, t_fault or 0.0)
    return FaultRun(fault, moment, t_fault, invariants, outcome, t_handover, path, note)


def table(runs: Sequence[FaultRun], baseline: Optional[float]) -> str:
    """Return the markdown table of the runs (fault x moment)."""
    lines = ['| fault | moment | at (s) | invariants | what the robot did | handover delay (s) |',
             '|---|---|---|---|---|---|']
    for r in runs:
        failed = [f'**{k}: {d}**' for k, (h, d) in r.invariants.items() if not h]
        inv = 'all held' if r.held else '; '.join(failed or [r.note or 'not injected'])
        delay = (f'{r.t_handover - baseline:+.2f}' if r.t_handover is not None
                 and baseline is not None else '–')
        at = f'{r.t_fault:.2f}' if r.t_fault is not None else '–'
        did = f'{r.outcome}; {" → ".join(r.path)}' if r.path else r.outcome
        if r.fault.startswith('recorder:'):
            did = 'the recording ends at the signal; the run goes on unrecorded'
        lines.append(f'| `{r.fault}` | {r.moment} | {at} | {inv} | {did} | {delay} |')
    return '\n'.join(lines) + '\n'


def join_tables(outs: Sequence[str]) -> Tuple[str, bool]:
    """Return one table of the passes saved in ``outs`` and whether every run held."""
    lines: List[str] = []
    held = True
    for out in outs:
        data = json.loads((pathlib.Path(out) / 'faults.json').read_text())
        runs = [FaultRun(**r) for r in data['runs']]
        held &= all(r.held for r in runs)
        rows = table(runs, data['baseline_handover_s']).splitlines()
        lines += rows if not lines else rows[2:]  # one header
    return '\n'.join(lines) + '\n', held


def _write_docs(docs: Sequence[str], text: str) -> None:
    """Put the table into the generated ``faults`` block of each file of ``docs``."""
    for doc in docs:
        path = pathlib.Path(doc)
        path.write_text(replace_blocks(path.read_text(), {'faults': text}))


def build_parser() -> argparse.ArgumentParser:
    """Return the command line parser of ``psm-fault-suite``."""
    parser = argparse.ArgumentParser(prog='psm-fault-suite', description=__doc__.split('\n')[0])
    parser.add_argument('--out', help='output folder (required unless --join)')
    parser.add_argument('--faults', nargs='+', default=FAULTS, help='faults to run')
    parser.add_argument('--moments', nargs='+', default=list(MOMENTS), choices=list(MOMENTS))
    parser.add_argument('--rtf', type=float, default=0.5, help='real-time factor of the clock')
    parser.add_argument('--transport', default=DEFAULT_TRANSPORT, choices=TRANSPORTS,
                        help='DDS transport of the nodes (FASTDDS_BUILTIN_TRANSPORTS)')
    parser.add_argument('--docs', nargs='*', default=[],
                        help="markdown files whose generated 'faults' block gets the table")
    parser.add_argument('--join', nargs='+', metavar='OUT',
                        help='run nothing: one table of these earlier --out folders')
    parser.add_argument('--resume', action='store_true',
                        help="keep the runs --out's faults.json has and run only the rest")
    return parser


def _save(out: pathlib.Path, transport: str, base: FaultRun, runs: Sequence[FaultRun],
          complete: bool) -> None:
    """Write ``faults.json`` (atomically: an interrupted pass keeps the runs it has done)."""
    path = out / 'faults.json'
    tmp = path.with_suffix('.json.tmp')
    tmp.write_text(json.dumps(
        {'transport': transport, 'baseline_handover_s': base.t_handover,
         'baseline': dataclasses.asdict(base), 'complete': complete,
         'runs': [dataclasses.asdict(r) for r in runs]}, indent=1))
    os.replace(tmp, path)


def _load(out: pathlib.Path, transport: str) -> Tuple[Optional[FaultRun], List[FaultRun]]:
    """Return the undisturbed run and the runs of ``out``'s faults.json (none: None, [])."""
    path = out / 'faults.json'
    if not path.exists():
        return None, []
    data = json.loads(path.read_text())
    if data.get('transport') != transport:
        raise SystemExit(f'--resume: {path} was run on {data.get("transport")}, not {transport}')
    return FaultRun(**data['baseline']), [FaultRun(**r) for r in data['runs']]


def _run_or_record(fault: str, moment: str, out: pathlib.Path, rtf: float,
                   transport: str) -> FaultRun:
    """Run one fault; a run that cannot run (RuntimeError, OSError) is recorded, not raised."""
    try:
        return run_fault(fault, moment, out, rtf, transport)
    except (RuntimeError, OSError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else repr(exc)
        return FaultRun(fault, moment, None, {}, 'not run', None, [], f'run failed: {first}')


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the fault suite; exit 1 if an invariant failed."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.join:
        text, held = join_tables(args.join)
        _write_docs(args.docs, text)
        print(text)
        return 0 if held else 1
    if not args.out:
        parser.error('--out is required (or --join)')
    for fault in args.faults:
        if fault not in FAULTS:
            parser.error(f'--faults: unknown fault {fault!r} (known: {", ".join(FAULTS)})')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plan = [(f, m) for f in args.faults for m in args.moments]
    start = time.monotonic()

    def log(text: str) -> None:
        print(text, file=sys.stderr, flush=True)
    base, runs = _load(out, args.transport) if args.resume else (None, [])
    done = {(r.fault, r.moment) for r in runs if not r.note.startswith('run failed')}
    runs = [r for r in runs if (r.fault, r.moment) in done]
    if base is None:
        base = run_fault('none', 'mid_reach', out, args.rtf, args.transport)
    log(f'[0/{len(plan)}] undisturbed: {base.outcome} at {base.t_handover}'
        + (f'; {len(done)} runs kept' if done else ''))
    todo = [(f, m) for f, m in plan if (f, m) not in done]
    _save(out, args.transport, base, runs, not todo)
    for k, (fault, moment) in enumerate(todo, 1):
        run = _run_or_record(fault, moment, out, args.rtf, args.transport)
        runs.append(run)
        _save(out, args.transport, base, runs, k == len(todo))
        elapsed = time.monotonic() - start
        eta = elapsed / (k + 1) * (len(todo) - k)
        bar = '#' * int(30 * k / len(todo))
        log(f'[{bar:<30}] {k}/{len(todo)} {fault}@{moment}: '
            f'{"held" if run.held else "FAILED"}, {run.outcome} (eta {eta / 60:.0f} min)')
    order = {fm: k for k, fm in enumerate(plan)}
    runs.sort(key=lambda r: order.get((r.fault, r.moment), len(order)))
    _save(out, args.transport, base, runs, True)
    text = table(runs, base.t_handover)
    (out / 'faults.md').write_text(text)
    _write_docs(args.docs, text)
    print(text)
    return 0 if all(r.held for r in runs) else 1


if __name__ == '__main__':
    sys.exit(main())
