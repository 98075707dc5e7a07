"""The plant kinds, one entry each: what a kind loads, runs, publishes and reads back.

Every path that depends on the kind of plant asks this registry instead of testing the kind
itself: the runner (``python -m hfd_sim.run``, which picks its runner by :func:`of_scenario`),
``python -m hfd_control.analyze`` (which reads a bag back by :func:`of_run`), the offline loop
and the metrics. Two kinds (:class:`~hfd_control.core.choices.PlantModel`):

* ``two_mass`` — the hybrid feed drive of thesis Ch. 2-3 (:mod:`hfd_control.core.scenario`,
  the default: a scenario file without ``plant.kind``);
* ``lti`` — a generic over-actuated LTI plant, thesis §4.4 (``plant.kind: lti``,
  :mod:`hfd_control.core.mimo.scenario`).

Adding a kind is one :class:`PlantKindEntry` here (and its runner in ``hfd_sim.run.RUNNERS``).
No ROS here: the graph runners are hfd_sim's.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from hfd_control.core.choices import PlantModel


@dataclass(frozen=True)
class PlantKindEntry:
    """One plant kind. Each field is a function, imported when called (a kind costs nothing
    until it is used)."""

    kind: PlantModel
    #: the scenario file at this path is of this kind
    is_scenario: Callable[[str], bool]
    #: the stored run description of a bag (``BagReader.run_data()``) is of this kind
    is_run: Callable[[Mapping[str, str]], bool]
    #: ``load(path, **overrides)`` -> the kind's scenario (data only, validated)
    load: Callable[..., Any]
    #: the topic table of the kind's lock-step graph (:mod:`hfd_control.contract`)
    topics: Callable[..., Any]
    #: the CDR codecs of those topics (``codecs(scenario_design)`` for an lti plant)
    codecs: Callable[..., Any]
    #: ``offline(scenario, allocator)`` -> the kind's run log, sample by sample in the graph's
    #: order (the reference of its graph)
    offline: Callable[..., Any]
    #: ``read_back(path, progress)`` -> ``(run, metrics)``: the run read from its bag and its
    #: JSON metrics, computed by the kind's own metrics function
    read_back: Callable[[str, bool], tuple[Any, dict[str, Any]]]


# --- the two-mass feed drive -------------------------------------------------------------------
def _two_mass_is_scenario(path: str) -> bool:
    return not _lti_is_scenario(path)


def _two_mass_is_run(data: Mapping[str, str]) -> bool:
    return not _lti_is_run(data)


def _two_mass_load(path: str | None = None, **overrides: Any) -> Any:
    from hfd_control.core.scenario import load_scenario
    return load_scenario(path, **overrides)


def _two_mass_topics() -> Any:
    from hfd_control.contract import TOPICS
    return TOPICS


def _two_mass_codecs() -> Any:
    from hfd_control.contract import CODECS
    return CODECS


def _two_mass_offline(sc: Any, allocator: str | None = None) -> Any:
    from hfd_control.core.simulation import offline_loop, run_loop
    if allocator is not None:
        sc = sc.replace(allocator=allocator)
    return run_loop(offline_loop(sc))


def _two_mass_read_back(path: str, progress: bool = True) -> tuple[Any, dict[str, Any]]:
    from hfd_control.runs.feed_drive import load_run, run_metrics
    run = load_run(path, progress=progress)
    return run, run_metrics(run)


# --- a generic LTI plant (thesis §4.4) ----------------------------------------------------------
def _lti_is_scenario(path: str) -> bool:
    from hfd_control.core.mimo.scenario import is_lti_file
    return is_lti_file(path)


def _lti_is_run(data: Mapping[str, str]) -> bool:
    from hfd_control.runs.run_data import is_lti_run
    return is_lti_run(data)


def _lti_load(path: str, **overrides: Any) -> Any:
    import dataclasses

    from hfd_control.core.mimo.scenario import load_scenario
    sc = load_scenario(path)
    return dataclasses.replace(sc, **overrides) if overrides else sc


def _lti_topics() -> Any:
    from hfd_control.contract import LTI_TOPICS
    return LTI_TOPICS


def _lti_codecs(system: Any) -> Any:
    from hfd_control.contract import lti_codecs
    from hfd_control.core.mimo.loop import system_channels
    return lti_codecs(system_channels(system))


def _lti_offline(system: Any, allocator: str) -> Any:
    from hfd_control.core.mimo.loop import build_mimo_loop, run_per_sample
    return run_per_sample(build_mimo_loop(system, allocator))


def _lti_read_back(path: str, progress: bool = True) -> tuple[Any, dict[str, Any]]:
    from hfd_control.runs.lti import lti_bag_metrics, load_lti_run
    run = load_lti_run(path)
    return run, lti_bag_metrics(run)


KINDS: dict[PlantModel, PlantKindEntry] = {
    PlantModel.TWO_MASS: PlantKindEntry(
        PlantModel.TWO_MASS, _two_mass_is_scenario, _two_mass_is_run, _two_mass_load,
        _two_mass_topics, _two_mass_codecs, _two_mass_offline, _two_mass_read_back),
    PlantModel.LTI: PlantKindEntry(
        PlantModel.LTI, _lti_is_scenario, _lti_is_run, _lti_load, _lti_topics, _lti_codecs,
        _lti_offline, _lti_read_back),
}
#: the kinds that name themselves in the file or the bag, tried first; the two-mass feed
#: drive is the default
_ORDER = (PlantModel.LTI, PlantModel.TWO_MASS)


def of_scenario(path: str | None) -> PlantKindEntry:
    """The kind of the scenario file ``path`` (None: the default scenario, the feed drive)."""
    if path is None:
        return KINDS[PlantModel.TWO_MASS]
    return next(KINDS[k] for k in _ORDER if KINDS[k].is_scenario(path))


def of_run(data: Mapping[str, str]) -> PlantKindEntry:
    """The kind of the run whose stored description (``BagReader.run_data()``) is ``data``."""
    return next(KINDS[k] for k in _ORDER if KINDS[k].is_run(data))


def of_bag(path: str) -> PlantKindEntry:
    """The kind of the run in the bag at ``path`` (its run description; CRCs not checked)."""
    from hfd_control.bag.reader import BagReader
    with BagReader(path, verify=False) as bag:
        return of_run(bag.run_data())
