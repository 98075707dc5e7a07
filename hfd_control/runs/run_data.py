"""The run description a bag carries, so a bag alone is enough to analyse or replay a run.

Stored as string key/values (MCAP metadata record ``hfd_run`` at the start of the file, and
``custom_data`` of ``metadata.yaml``): the scenario file's YAML text, the overrides applied to it
(allocator, force limit, duration) and ``repr()`` of the resulting core ``Scenario``, which
:func:`scenario_from_run_data` uses to check that the rebuilt scenario is the same one.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from hfd_control.bag.errors import BagReadError
from hfd_control.core.choices import PlantModel

PREFIX = 'hfd.'


def run_data(scenario: Any, **extra: str) -> dict[str, str]:
    """String key/values describing a run of core ``Scenario`` ``scenario`` (plus ``extra``)."""
    from hfd_control.core.nominal_ch2 import controller_choice
    source = Path(scenario.source)
    text = source.read_text() if source.is_file() else ''
    limit = scenario.saturation.force_limit
    raw = scenario.saturation.raw_limit
    data = {
        'scenario_yaml': text,
        'scenario_source': str(scenario.source),
        'allocator': scenario.allocator,
        'force_limit_N': '' if limit is None else repr(float(limit)),
        'duration_s': '' if scenario.duration_s is None else repr(float(scenario.duration_s)),
        'rate_hz': repr(float(scenario.rate_hz)),
        'seed': str(scenario.seed),
        'raw_limit_N': 'null' if raw is None else f'{float(raw[0])!r},{float(raw[1])!r}',
        'n_steps': str(scenario.n_steps),
        'scenario_repr': repr(scenario),
        'controller': controller_choice(scenario),      # a --controller override (thesis Ch. 2)
    }
    machine = getattr(scenario, 'machine', None)
    if machine is not None:          # the simulated machine differs from the model (core.machine)
        data['plant_model'] = repr(scenario.plant)
        data['machine'] = repr(machine)
    data.update(extra)
    return {PREFIX + k: v for k, v in data.items()}


def scenario_from_run_data(data: Mapping[str, str]) -> Any:
    """Rebuild the core ``Scenario`` of a run from its stored description.

    Raises:
        BagReadError: the bag has no run description, or the rebuilt scenario differs.
    """
    from hfd_control.core.scenario import scenario_from_dict

    key = PREFIX + 'scenario_yaml'
    if key not in data:
        raise BagReadError('the bag holds no run description (hfd.scenario_yaml); it was not '
                           'recorded by hfd_sim.run --record')
    get = lambda name: data.get(PREFIX + name, '')  # noqa: E731
    sc = scenario_from_dict(yaml.safe_load(get('scenario_yaml')) or {}, get('scenario_source'))
    sc = sc.replace(allocator=get('allocator'),
                    duration_s=float(get('duration_s')) if get('duration_s') else None)
    sc = sc.with_force_limit(float(get('force_limit_N')) if get('force_limit_N') else None)
    if get('seed'):
        sc = sc.replace(seed=int(get('seed')))
    raw = get('raw_limit_N')         # absent from bags recorded before raw limits: none then
    sc = sc.with_raw_limit(None if raw in ('', 'null') else [float(x) for x in raw.split(',')])
    if get('controller'):                               # absent in bags before Ch. 2
        from hfd_control.core.nominal_ch2 import with_controller
        sc = with_controller(sc, get('controller'))
    stored = get('scenario_repr')
    if stored and repr(sc) != stored:
        fields = [f.name for f in dataclasses.fields(sc)]
        raise BagReadError(f'the scenario rebuilt from the bag differs from the recorded one '
                           f'(the core changed since the recording?; fields {fields}); '
                           f'recorded: {stored}; rebuilt: {sc!r}')
    return sc


def lti_run_data(scenario: Any, allocator: str, source: str | Path = '') -> dict[str, str]:
    """The run description of a generic LTI plant's run (``plant.kind: lti``, thesis §4.4):
    the scenario file's text, the allocator and the duration [s] it ran."""
    source = Path(source) if source else None
    data = {
        'plant_kind': PlantModel.LTI.value,
        'scenario_yaml': source.read_text() if source is not None and source.is_file() else '',
        'scenario_source': str(source or ''),
        'scenario_name': scenario.name,
        'allocator': allocator,
        'duration_s': repr(float(scenario.duration)),
        'rate_hz': repr(1.0 / scenario.dt),
        'n_steps': str(scenario.n_steps),
    }
    return {PREFIX + k: v for k, v in data.items()}


def is_lti_run(data: Mapping[str, str]) -> bool:
    """Whether a stored run description is one of :func:`lti_run_data`."""
    return data.get(PREFIX + 'plant_kind') == PlantModel.LTI


def lti_scenario_from_run_data(data: Mapping[str, str]) -> tuple[Any, str]:
    """``(LtiScenario, allocator)`` of a run described by :func:`lti_run_data`.

    Raises:
        BagReadError: the description has no scenario text or does not match its sample count.
    """
    from hfd_control.core.errors import ConfigError
    from hfd_control.core.mimo.scenario import scenario_from_dict

    get = lambda name: data.get(PREFIX + name, '')  # noqa: E731
    text = get('scenario_yaml')
    if not text:
        raise BagReadError('the bag of an lti run holds no scenario text (hfd.scenario_yaml)')
    try:
        sc = scenario_from_dict(yaml.safe_load(text), get('scenario_source') or '<bag>')
    except ConfigError as exc:
        raise BagReadError(f'the scenario stored in the bag is not valid: {exc}') from exc
    sc = dataclasses.replace(sc, duration=float(get('duration_s')))
    if str(sc.n_steps) != get('n_steps'):
        raise BagReadError(f'the bag records {get("n_steps")} samples, its scenario gives '
                           f'{sc.n_steps}')
    return sc, get('allocator')
