"""Parameter declarations with descriptors and ranges, checks, and the scenario they select.

Each node declares :data:`COMMON` plus its own :class:`Param` list. Ranges go into the
``ParameterDescriptor`` (rclpy refuses an out-of-range ``set_parameters`` itself) and
:func:`check_value` repeats them, plus choices and finiteness, in the node's on-set callback
(``add_on_set_parameters_callback``: it only validates, so a refused value keeps the old one and
the reason is returned to the caller); the node applies an accepted value in its post-set
callback (``add_post_set_parameters_callback``, rclpy ≥ 7). Read-only parameters (the scenario
selection) are fixed at start-up: every node takes the scenario from one place,
:func:`scenario_from_params`, and builds its own core block of it.
"""
import math
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)

from hfd_control.core.choices import ALLOCATORS, CONTROLLER_CHOICES, PlanSource


class Param(NamedTuple):
    """One ROS parameter: name, default, description (with unit), range or choices."""

    name: str
    default: Any
    description: str
    lo: Optional[float] = None
    hi: Optional[float] = None
    choices: Optional[Tuple[str, ...]] = None
    read_only: bool = False


def _one_of(values: Sequence[str]) -> str:
    """``a, b or c`` (a choice table in a description)."""
    return ', '.join(values[:-1]) + ' or ' + values[-1]


#: Parameters every hfd node declares.
COMMON: List[Param] = [
    Param('scenario_file', '', 'scenario YAML; empty = the installed reference scenario '
          '(config/scenarios/thesis_table_3_2.yaml)', read_only=True),
    Param('allocator', 'pb', 'allocator of the scenario: ' + _one_of(ALLOCATORS),
          choices=ALLOCATORS, read_only=True),
    Param('force_limit_N', 0.0, 'symmetric limit on u1 and u2 [N]; 0 = the scenario\'s limits',
          lo=0.0, hi=1.0e6, read_only=True),
    Param('duration_s', 0.0, 'simulated duration [s]; 0 = the whole scenario', lo=0.0,
          hi=3600.0, read_only=True),
    Param('controller', '', 'nominal feedback (thesis Ch. 2): empty = the scenario\'s; '
          + _one_of(CONTROLLER_CHOICES), choices=('',) + CONTROLLER_CHOICES, read_only=True),
    Param('plan', '', 'optimal allocator: where its planned move comes from: empty = the '
          'scenario\'s allocator.optimal.plan; ' + _one_of(PlanSource.values())
          + ' (docs/allocator_node.md)', choices=('',) + PlanSource.values(), read_only=True),
    Param('lockstep', True, 'true: wait for the inputs of sample k (simulation); false: '
          'free-running on the newest inputs (hardware)', read_only=True),
    Param('max_stamp_age_s', 0.01, 'drop a message older than the node\'s newest input by more '
          'than this [s] (stale)', lo=0.0, hi=60.0),
    Param('max_stamp_lead_s', 0.01, 'drop a message newer than the node\'s newest input by more '
          'than this [s] (future)', lo=0.0, hi=60.0),
    Param('diagnostics_period_s', 1.0, 'period of /hfd/diagnostics [s] (wall clock)',
          lo=0.01, hi=3600.0),
    Param('reject_log_period_s', 1.0, 'at most one log line per topic and reason per this '
          'period [s]', lo=0.0, hi=3600.0),
]


def descriptor(p: Param) -> ParameterDescriptor:
    """``ParameterDescriptor`` of ``p`` with its type, range and read-only flag."""
    d = ParameterDescriptor(name=p.name, description=p.description, read_only=p.read_only)
    if isinstance(p.default, bool):
        d.type = ParameterType.PARAMETER_BOOL
    elif isinstance(p.default, int):
        d.type = ParameterType.PARAMETER_INTEGER
        if p.lo is not None:
            d.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=0)]
    elif isinstance(p.default, float):
        d.type = ParameterType.PARAMETER_DOUBLE
        if p.lo is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(p.lo),
                                                         to_value=float(p.hi), step=0.0)]
    elif isinstance(p.default, str):
        d.type = ParameterType.PARAMETER_STRING
        if p.choices:
            d.additional_constraints = 'one of: ' + ', '.join(p.choices)
    return d


def check_value(p: Param, value: Any) -> Optional[str]:
    """Reason why ``value`` is not allowed for ``p``, or ``None``."""
    if isinstance(p.default, float) and not isinstance(value, bool):
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            return f'{p.name} must be a finite number, got {value!r}'
        if p.lo is not None and not p.lo <= value <= p.hi:
            return f'{p.name} must be in [{p.lo}, {p.hi}], got {value!r}'
    if p.choices and value not in p.choices:
        return f'{p.name} must be one of {", ".join(p.choices)}, got {value!r}'
    return None


def help_text(executable: str, summary: str, params: Sequence[Param],
              subscribes: Sequence[Tuple[str, str]], publishes: Sequence[Tuple[str, str]],
              module: str) -> str:
    """``--help`` text: what the node does, its parameters, topics and an example
    (``module``: the node's Python module, for ``python -m``)."""
    lines = [f'usage: {executable} [--help] [--ros-args --params-file config/hfd.yaml '
             '[-p name:=value ...]]', '', summary, '', 'parameters:']
    for p in params:
        rng = ''
        if p.lo is not None:
            rng = f' [{p.lo}, {p.hi}]'
        elif p.choices:
            rng = ' {' + ', '.join(p.choices) + '}'
        ro = ', read-only' if p.read_only else ''
        lines.append(f'  {p.name} (default {p.default!r}{rng}{ro}): {p.description}')
    lines += ['', 'subscribes:'] + [f'  {t}  {d}' for t, d in subscribes]
    lines += ['', 'publishes:'] + [f'  {t}  {d}' for t, d in publishes]
    lines += ['', 'example:',
              f'  ros2 run hfd_control {executable} --ros-args '
              '--params-file config/hfd.yaml -p allocator:=pb',
              f'  python -m {module} --ros-args '
              '--params-file config/hfd.yaml']
    return '\n'.join(lines)


def scenario_from_params(values: Dict[str, Any]):
    """The core ``Scenario`` selected by the common parameters (one place for every node)."""
    from hfd_control.core.factory import check_design
    from hfd_control.core.scenario import load_scenario
    overrides = {'duration_s': float(values['duration_s'])} if values['duration_s'] else {}
    sc = load_scenario(path=values['scenario_file'] or None, allocator=values['allocator'],
                       force_limit=values['force_limit_N'] or None, **overrides)
    check_design(sc)
    if values.get('controller'):
        from hfd_control.core.nominal_ch2 import with_controller
        sc = with_controller(sc, values['controller'])
    if values.get('plan'):
        import dataclasses
        sc = sc.replace(optimal=dataclasses.replace(sc.optimal, plan=values['plan']))
    return sc
