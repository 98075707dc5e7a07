"""Run the reference scenario: ``python -m hfd_sim.run [--scenario FILE]
[--allocator none|smb|pb|optimal] [--force-limit N] [--seed N] [--json] [--backend offline|ros]
[--processes] [--handoff intra|dds] [--record DIR] [--plant sim|cia402]
[--rate 1000|2000|10000]
[--controller pid|full|ee_direct|ee_indirect]``.

Without ``--allocator`` the four rows of thesis Table 3.2 run (none, SMB, PB, PB at ±100 N),
then the optimal allocator without and with the ±100 N limit. An offline row's ``wall_s`` is its
sample loop, timed here (:func:`run_offline_timed`); a graph row's is the runner's
(:mod:`hfd_sim.graph`). The scenario's plant kind (:mod:`hfd_control.plant_kinds`) picks the
runner (:data:`RUNNERS`): a scenario with ``plant.kind: lti`` (a generic over-actuated LTI
plant, thesis §4.4) runs none, SMB and PB (:mod:`hfd_sim.lti_run`).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from typing import Any, Dict, List, Optional, Tuple

from hfd_control.core.errors import HfdError
from hfd_control.core.input_checks import check_graph_rate, check_resources
from hfd_control.core.choices import (ALLOCATORS, CONTROLLER_CHOICES, Backend, BoundMethod,
                                      ForecastKind, Handoff, PlanSource, PlantKind, PlantModel)
from hfd_control.core.scenario import load_scenario
from hfd_control.plant_kinds import KINDS, of_scenario
from hfd_control.core.simulation import loop_metrics, offline_loop, run_loop
from hfd_control.core.factory import check_design
from hfd_sim.graph_common import check_new_bag
from hfd_sim.signals import Interrupted, stop_on_signals

# thesis Table 3.2 (simulation): max err, RMS err [µm], P1, P2, P_total [W]
THESIS_TABLE_3_2 = {
    ('none', None): (22.73, 8.96, 0.0, 21.982, 21.982),
    ('smb', None): (23.08, 9.41, 0.038, 11.092, 11.130),
    ('pb', None): (22.73, 8.96, 0.047, 1.108, 1.155),
    ('pb', 100.0): (22.73, 8.96, 0.034, 1.396, 1.430),
}
#: (allocator, low-passed force limit [N], raw limits on): the thesis rows under the thesis'
#: conditions (no raw force limit: the thesis bounds only low-passed forces), then the rows on
#: the machine, with the Roh'lix nut's 444 N (the scenario's saturation.raw_limit_N)
ROWS: List[Tuple[str, Optional[float], bool]] = (
    [key + (False,) for key in THESIS_TABLE_3_2]
    + [('pb', None, True), ('optimal', None, True), ('optimal', 100.0, True)])
LABELS = {('none', None): 'no allocator', ('smb', None): 'SMB allocator',
          ('pb', None): 'PB allocator', ('optimal', None): 'optimal allocator'}


def _label(allocator, limit, raw=None):
    name = {'none': 'no', 'optimal': 'optimal'}.get(allocator, allocator.upper())
    label = LABELS.get((allocator, limit),
                       f'{name} allocator' + (f' ±{limit:g} N' if limit else ''))
    return label + (f', raw≤{raw[0]:g}' if raw else '')


def format_table(results) -> str:
    head = (f'{"":34s} {"max err":>9s} {"RMS err":>9s} {"P1":>8s} {"P2":>8s} {"P_total":>8s} '
            f'{"P_opt":>7s} {"P_caus":>7s} {"P/P_opt":>8s} {"LP |u|":>7s} {"raw|u1|":>7s}'
            f'   thesis P_total\n'
            f'{"":34s} {"[µm]":>9s} {"[µm]":>9s} {"[W]":>8s} {"[W]":>8s} {"[W]":>8s} '
            f'{"[W]":>7s} {"[W]":>7s} {"":>8s} {"[N]":>7s} {"[N]":>7s}\n')
    lines = []
    for m in results:
        key = (m['allocator'], m['force_limit_N'])
        raw = m.get('raw_limit_N')
        ref = THESIS_TABLE_3_2.get(key) if raw is None else None
        lines.append(
            f'{_label(*key, raw):34s} {m["max_err_um"]:9.2f} {m["rms_err_um"]:9.2f} '
            f'{m["P1_W"]:8.3f} '
            f'{m["P2_W"]:8.3f} {m["P_total_W"]:8.3f} {m["P_opt_W"]:7.3f} '
            + (f'{m["P_causal_W"]:7.3f} ' if m.get('P_causal_W') is not None else f'{"-":>7s} ')
            + f'{m["P_total_W"] / m["P_opt_W"]:8.1f} {m["max_lowpass_force_N"]:7.1f} '
            f'{m["max_raw_force_N"][0]:7.1f}   ' + (f'{ref[4]:.3f}' if ref else '-'))
    first = results[0]
    backend = first.get('backend', 'offline')
    if 'rtf' in first:
        backend += ' (rtf ' + ', '.join(f'{m["rtf"]:.2f}' for m in results) + ')'
    foot = (f'\nbackend {backend}; rate {first["rate_hz"]:g} Hz, seed {first["seed"]}, duration '
            f'{first["duration_s"]:.3f} s, {first["steps"]} samples\nP_opt = non-causal energy '
            f'floor of the same table motion; P_caus = causal limit (docs/optimal_allocator.md); '
            f'LP |u| = largest 16 Hz low-passed force; raw|u1| = largest screw-drive force; '
            f'raw≤L: the raw limit of u1 in N (rows without it: thesis conditions)')
    return head + '\n'.join(lines) + foot


#: ``--rate`` presets [Hz] -> scenario file next to thesis_table_3_2.yaml
RATE_PRESETS = {1000.0: 'cia402_1khz.yaml', 2000.0: 'cia402_2khz.yaml',
                10000.0: 'thesis_table_3_2.yaml'}


def preset_scenario(rate_hz: float) -> str:
    """Path of the scenario preset for ``rate_hz`` (same directory as the default scenario)."""
    from pathlib import Path
    return str(Path(str(load_scenario().source)).parent / RATE_PRESETS[float(rate_hz)])


def main(argv=None) -> int:
    """Parse the command line and hand it to the runner of the scenario's plant kind
    (:data:`RUNNERS`, by :func:`hfd_control.plant_kinds.of_scenario`)."""
    ap = build_parser()
    args = ap.parse_args(argv)
    return RUNNERS[of_scenario(args.scenario).kind](args, ap)


def build_parser() -> argparse.ArgumentParser:
    """The options of every plant kind (a kind's runner refuses those it has no use for)."""
    ap = argparse.ArgumentParser(prog='python -m hfd_sim.run', description=__doc__.split('\n')[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog='example: python -m hfd_sim.run --allocator pb --json')
    ap.add_argument('--scenario', help='scenario YAML (default config/scenarios/'
                    'thesis_table_3_2.yaml)')
    ap.add_argument('--allocator', choices=list(ALLOCATORS),
                    help='run one allocator (default: the four rows of Table 3.2, then optimal '
                    'without and with the ±100 N limit)')
    ap.add_argument('--raw-limit', type=float, nargs=2, metavar=('U1', 'U2'),
                    help='raw force limits [N] of the screw drive and the linear motor '
                    "(default: the scenario's saturation.raw_limit_N, 444 1000)")
    ap.add_argument('--no-raw-limit', action='store_true',
                    help='no raw force limit (the thesis conditions)')
    ap.add_argument('--seed', type=int, metavar='N',
                    help="override the scenario's noise seed (integer >= 0)")
    ap.add_argument('--force-limit', type=float, metavar='N',
                    help='symmetric force limit [N] for the saturation handler (> 0)')
    ap.add_argument('--bound', choices=BoundMethod.values(),
                    help='with --force-limit and allocator optimal: hold the low-passed bound in '
                    'the saturation handler (handler, the default) or in the allocator\'s own '
                    'receding-horizon QP (qp); overrides saturation.bound')
    ap.add_argument('--json', action='store_true', help='print JSON (one object per run)')
    ap.add_argument('--backend', choices=Backend.values(), default=Backend.OFFLINE.value,
                    help='offline core loop, or the ROS 2 node graph (lock-step)')
    ap.add_argument('--processes', action='store_true',
                    help='with --backend ros: one process per node')
    ap.add_argument('--handoff', choices=Handoff.values(), default=Handoff.INTRA.value,
                    help='with --backend ros in one process: intra (the nodes pass samples on '
                    'an intra-process bus, DDS only for readers elsewhere) or dds (every hop '
                    'over DDS); docs/realtime_chain.md')
    ap.add_argument('--record', metavar='DIR', help='with --backend ros: record an MCAP bag')
    ap.add_argument('--domain-id', type=int, metavar='N',
                    help='with --backend ros: ROS domain of the graph, 0..101 (default: '
                         '$ROS_DOMAIN_ID or 0); give concurrent runs different domains')
    ap.add_argument('--duration', type=float, metavar='S', help='override the run length [s]')
    ap.add_argument('--controller', choices=CONTROLLER_CHOICES,
                    help='nominal feedback: the Table 3.1 PID or a Ch. 2 state feedback gain set '
                    '(overrides controller.feedback/gains of the scenario)')
    ap.add_argument('--forecast', choices=ForecastKind.values(),
                    help='optimal allocator: forecast u0 with a controller identified from the '
                    'data (agnostic, the default) or with the model of the Table 3.1 controller '
                    '(model); overrides allocator.optimal.forecast')
    ap.add_argument('--plan', choices=PlanSource.values(),
                    help='optimal allocator: where the planned move it previews comes from: the '
                    'scenario\'s trajectory (scenario, the default), the whole plan the '
                    'trajectory publishes on /hfd/plan (topic), or none: r[k] of '
                    '/hfd/reference extrapolated (hold); overrides allocator.optimal.plan')
    ap.add_argument('--hold-order', type=int, choices=(0, 1, 2), metavar='P',
                    help='with --plan hold: the reference ahead held (0), at constant velocity '
                    '(1) or constant acceleration (2); overrides allocator.optimal.hold_order')
    ap.add_argument('--plant', choices=PlantKind.values(), default=PlantKind.SIM.value,
                    help='with --backend ros: plant_sim, or the cia402_driver node with '
                    'simulated CANopen CiA 402 drives (python-can virtual bus)')
    ap.add_argument('--rate', type=float, choices=sorted(RATE_PRESETS), metavar='HZ',
                    help='scenario preset of this rate: 1000 or 2000 (cia402 PID presets, '
                    'config/scenarios/cia402_*.yaml) or 10000 (Table 3.2)')
    return ap


def run_two_mass(args, ap) -> int:
    """The runner of the two-mass feed drive: each row of :func:`table_rows` offline or
    through the node graph, then the table (or JSON)."""
    check_two_mass_args(args, ap)
    rows = table_rows(args)
    results = []
    record = None
    label = ''
    t_start = time.monotonic()
    try:
        with stop_on_signals():
            for allocator, limit, raw in rows:
                label = _label(allocator, limit)
                sc = row_scenario(args, allocator, limit, raw)
                label = _label(allocator, limit, sc.saturation.raw_limit)
                record = record_path(args, allocator, limit, raw, len(rows))
                m = run_row(args, sc, label, record)
                results.append(m)
                record = None
                if not args.json:
                    print(f'  ran {label}: {m["wall_s"]:.2f} s wall', file=sys.stderr)
    except HfdError as exc:                 # the one root: core, bag and CiA 402 errors
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(interrupted_line(exc, label, time.monotonic() - t_start, args, record),
              file=sys.stderr)
        return exc.exit_code
    if args.json:
        out = results[0] if len(results) == 1 else results
        print(json.dumps(out, indent=None if len(results) == 1 else 1, default=_jsonable))
    else:
        print(format_table(results))
    return 0


def _run_lti(args, ap) -> int:
    from hfd_sim.lti_run import main_lti
    return main_lti(args, ap)


#: plant kind -> its runner ``(args, parser) -> exit code``
RUNNERS = {PlantModel.TWO_MASS: run_two_mass, PlantModel.LTI: _run_lti}


def check_two_mass_args(args, ap) -> None:
    """Refuse option combinations the feed-drive runner cannot run (``ap.error``: exit 2)."""
    if args.rate is not None and args.scenario:
        ap.error('--rate picks a preset scenario; give --rate or --scenario, not both')
    if args.plant != PlantKind.SIM and args.backend != Backend.ROS:
        ap.error('--plant cia402 needs --backend ros')
    if args.rate is not None:
        args.scenario = preset_scenario(args.rate)
    if args.force_limit is not None and not args.force_limit > 0:
        ap.error(f'--force-limit must be > 0 N, got {args.force_limit}')
    if args.backend == Backend.OFFLINE and (args.processes or args.record
                                            or args.domain_id is not None):
        ap.error('--processes, --record and --domain-id need --backend ros')
    if args.handoff != Handoff.INTRA and (args.backend != Backend.ROS or args.processes):
        ap.error('--handoff dds needs --backend ros in one process (--processes is always DDS)')
    if args.seed is not None and args.seed < 0:
        ap.error(f'--seed must be an integer >= 0, got {args.seed}')
    if args.domain_id is not None and not 0 <= args.domain_id <= 101:
        ap.error(f'--domain-id must be in 0..101 (Fast DDS ports), got {args.domain_id}')
    if args.raw_limit is not None and (args.no_raw_limit
                                       or not all(x > 0 for x in args.raw_limit)):
        ap.error('--raw-limit needs two numbers > 0 N and excludes --no-raw-limit, got '
                 f'{args.raw_limit}')


def table_rows(args) -> List[Tuple[str, Optional[float], bool]]:
    """``(allocator, force limit, raw limits on)`` of each run: the table's :data:`ROWS`, the
    one ``--allocator``, or an identification run's own allocator."""
    if args.allocator is not None:
        return [(args.allocator, args.force_limit, True)]
    if args.scenario and _has_excitation(args.scenario):
        # an identification run (core.excitation): its own allocator only, not the table rows
        return [(load_scenario(args.scenario).allocator, args.force_limit, True)]
    return ROWS


def row_scenario(args, allocator: str, limit: Optional[float], raw: bool):
    """The scenario of one row: the file with the row's allocator and limits and the command
    line's overrides, its design checked (:func:`hfd_control.core.factory.check_design`)."""
    kw = {} if args.duration is None else {'duration_s': args.duration}
    if args.seed is not None:
        kw['seed'] = args.seed
    sc = KINDS[PlantModel.TWO_MASS].load(args.scenario, allocator=allocator, **kw)
    check_design(sc)
    sc = sc.with_force_limit(limit)
    if args.controller:
        from hfd_control.core.nominal_ch2 import with_controller
        sc = with_controller(sc, args.controller)
    if args.bound:
        sc = sc.replace(saturation=dataclasses.replace(sc.saturation, bound=args.bound))
    if args.forecast:
        sc = sc.replace(optimal=dataclasses.replace(sc.optimal, forecast=args.forecast))
    if args.plan:
        sc = sc.replace(optimal=dataclasses.replace(sc.optimal, plan=args.plan))
    if args.hold_order is not None:
        sc = sc.replace(optimal=dataclasses.replace(sc.optimal, hold_order=args.hold_order))
    if args.no_raw_limit or not raw or args.raw_limit is not None:
        lim = tuple(args.raw_limit) if args.raw_limit is not None and raw else None
        sc = sc.with_raw_limit(lim)
    return sc


def record_path(args, allocator: str, limit: Optional[float], raw: bool,
                n_rows: int) -> Optional[str]:
    """The bag directory of one row (``--record`` itself for one row, else a directory per
    row inside it); None without ``--record`` or offline."""
    if args.backend != Backend.ROS or not args.record:
        return None
    if n_rows == 1:
        return args.record
    suffix = (f'_{limit:g}N' if limit else '') + ('_raw' if raw else '')
    return f'{args.record.rstrip("/")}/{allocator}{suffix}'


def run_row(args, sc, label: str, record: Optional[str]) -> Dict[str, Any]:
    """One row's run (offline, or the node graph recording into ``record``): its JSON object."""
    backend = args.backend + ('-processes' if args.processes else '')
    if args.backend == Backend.ROS:
        check_graph_rate(sc)
    estimate = check_resources(sc, backend)
    if sc.n_steps > LONG_RUN_SAMPLES:
        print(f'  {label}: {estimate}', file=sys.stderr)
    if args.backend == Backend.OFFLINE:
        m = run_offline_timed(sc)
    else:
        from hfd_sim.graph import run_ros
        if record is not None:
            check_new_bag(record)
        m = run_ros(sc, processes=args.processes, record=record, plant=args.plant,
                    domain_id=args.domain_id, handoff=args.handoff)
    m['backend'] = args.backend
    return m


def _has_excitation(path: str) -> bool:
    """The scenario file holds an ``excitation:`` (an identification run)."""
    try:
        return load_scenario(path).excitation is not None
    except HfdError:
        return False                 # the run itself reports what is wrong with the file


def run_offline_timed(sc) -> Dict[str, Any]:
    """The offline core run of ``sc`` (its JSON object); ``wall_s`` [s] = the sample loop
    alone, timed here (the core reads no clock): building the blocks, the saturation
    handler's calibration and the metrics are outside it."""
    loop = offline_loop(sc)
    t0 = time.perf_counter()
    log = run_loop(loop)
    wall = time.perf_counter() - t0
    return loop_metrics(loop, log, wall)


#: Runs longer than this many samples print their memory/time estimate first (1 min at 10 kHz).
LONG_RUN_SAMPLES = 600_000


def interrupted_line(exc: Interrupted, label: str, elapsed_s: float, args, record) -> str:
    """The one line printed when a signal stopped the run: what ran, that the graph is down,
    and what the bag holds (read back, so "indexed" is checked, not assumed)."""
    what = 'every node process stopped' if args.processes else 'graph stopped'
    line = f'stopped by {exc.name} after {elapsed_s:.1f} s during ' + (
        f'the {label} run' if label else 'start-up')
    if args.backend == Backend.ROS:
        line += f': {what}'
    if record:
        from hfd_control.bag.errors import BagError
        from hfd_control.bag.reader import BagReader
        try:
            with BagReader(record) as bag:
                line += f'; bag {record} finished: {bag.message_count()} messages, indexed'
        except (BagError, OSError) as err:
            line += f'; bag {record} NOT finished ({err})'
    return line


def _jsonable(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return str(x)


if __name__ == '__main__':
    sys.exit(main())
