"""The runner of a generic LTI plant (``plant.kind: lti``, thesis §4.4) behind
``python -m hfd_sim.run --scenario FILE`` (``hfd_sim.run.RUNNERS``; the plant kind's load and
offline loop from :data:`hfd_control.plant_kinds.KINDS`): the runs without allocation, with SMB
and with PB (or ``--allocator``), offline (:func:`hfd_control.core.mimo.loop.run_per_sample`,
the graph's sample order) or through the
lock-step node graph (``--backend ros``, :mod:`hfd_sim.lti_graph`, optionally ``--record DIR``),
with Table 4.1's columns per allocator: ``max_dy`` (against the offline run without
allocation), ``P_bar_total_W``, ``P_W`` (steady state per input), ``P_total_W``.
"""
from __future__ import annotations

import json
import sys
import warnings
from typing import Any, Dict, Optional, Sequence

from hfd_control.core.choices import AllocatorKind, Backend, PlantKind, PlantModel
from hfd_control.core.mimo.loop import loop_metrics
from hfd_control.core.mimo.simulation import ALLOCATORS, build_system
from hfd_control.plant_kinds import KINDS

#: hfd_sim.run options that describe the two-mass feed drive only.
HFD_ONLY = (('force_limit', '--force-limit'), ('raw_limit', '--raw-limit'),
            ('no_raw_limit', '--no-raw-limit'), ('seed', '--seed'),
            ('controller', '--controller'), ('rate', '--rate'), ('processes', '--processes'),
            ('bound', '--bound'))


def run_lti(path: str, allocators: Sequence[str] = ALLOCATORS, backend: str = 'offline',
            record: Optional[str] = None, domain_id: Optional[int] = None,
            duration: Optional[float] = None) -> Dict[str, Any]:
    """Design the scenario's blocks, run each allocator, return the JSON-ready result (one row
    per allocator, keyed by its name). ``record`` with several allocators: ``record/<name>``."""
    from hfd_control.mimo import design_json
    lti = KINDS[PlantModel.LTI]
    sc = lti.load(path, **({} if duration is None else {'duration': float(duration)}))
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')          # scipy's BadCoefficients on W_d's tf2ss
        system = build_system(sc)
    ref = lti.offline(system, AllocatorKind.NONE)
    out: Dict[str, Any] = {'scenario': sc.name, 'plant': 'lti', 'backend': backend,
                           'dt_s': sc.dt, 'duration_s': sc.duration, 'steps': sc.n_steps,
                           'steady_window_s': min(sc.steady_window, sc.duration),
                           **design_json(system)}
    for kind in allocators:
        extra: Dict[str, Any] = {}
        if backend == Backend.OFFLINE:
            run = ref if kind == AllocatorKind.NONE else lti.offline(system, kind)
        else:
            from hfd_sim.lti_graph import run_lti_inprocess
            bag = None
            if record:
                bag = record if len(allocators) == 1 else f'{record.rstrip("/")}/{kind}'
            extra = run_lti_inprocess(system, kind, record=bag, domain_id=domain_id,
                                      source=path)
            run = extra.pop('run')
        out[kind] = {**loop_metrics(system, run, ref['y']), **extra}
    return out


def main_lti(args, ap) -> int:
    """``hfd_sim.run``'s ``main`` for an lti scenario (``args`` parsed there)."""
    from hfd_control.bag.errors import BagError
    from hfd_control.core.errors import HfdError
    from hfd_control.mimo import table
    from hfd_sim.graph_common import check_new_bag
    from hfd_sim.signals import Interrupted, deferred, stop_on_signals
    given = [flag for name, flag in HFD_ONLY if getattr(args, name)]
    if args.plant != PlantKind.SIM:
        given.append('--plant')
    if given:
        ap.error(f'{", ".join(given)}: options of the two-mass feed drive, not for an lti plant '
                 f'(plant.kind: lti); allowed: --allocator none|smb|pb, --backend, --record, '
                 f'--domain-id, --duration, --json')
    if args.allocator not in (None,) + ALLOCATORS:
        ap.error(f'--allocator must be one of {", ".join(ALLOCATORS)} for an lti plant, got '
                 f'{args.allocator!r}')
    if args.backend == Backend.OFFLINE and (args.record or args.domain_id is not None):
        ap.error('--record and --domain-id need --backend ros')
    if args.duration is not None and not args.duration > 0:
        ap.error(f'--duration must be > 0 s, got {args.duration}')
    allocators = ALLOCATORS if args.allocator is None else (args.allocator,)
    try:
        if args.record:
            for kind in allocators:
                check_new_bag(args.record if len(allocators) == 1
                              else f'{args.record.rstrip("/")}/{kind}')
        with stop_on_signals(), deferred():
            out = run_lti(args.scenario, allocators, args.backend, args.record, args.domain_id,
                          args.duration)
    except (HfdError, BagError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(f'stopped by {exc.name}', file=sys.stderr)
        return exc.exit_code
    print(json.dumps(out, default=float) if args.json else table(out) + _footer(out))
    return 0


def _footer(out: Dict[str, Any]) -> str:
    """Backend, samples, wall time and bag of each row (text output)."""
    lines = [f"\nbackend {out['backend']}; dt {out['dt_s']:g} s, {out['steps']} samples; "
             f"max|Δy| against the offline run without allocation; P [W] = uᵀRu, steady = last "
             f"{out['steady_window_s']:g} s"]
    for kind in ALLOCATORS:
        row = out.get(kind, {})
        if 'wall_s' in row:
            line = f"  {kind}: {row['wall_s']:.2f} s wall (rtf {row['rtf']:.3f})"
            if 'bag' in row:
                line += (f", bag {row['bag']['path']}: "
                         f"{sum(row['bag']['messages'].values())} messages")
            lines.append(line)
    return '\n'.join(lines)
