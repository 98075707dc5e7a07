"""Run the lock-step node graph without launch files: ``--backend ros`` of ``hfd_sim.run``.

:func:`run_ros` picks the runner; the graph code lives in its siblings, and the names below are
re-exported from them:

* :mod:`hfd_sim.inprocess` — :func:`run_inprocess`: the five nodes in ONE process on an
  ``EventsExecutor``, each with its block of one core ``Loop``, the blocks wrapped by
  :mod:`hfd_sim.recording` (one wrapper, no extra topics) to log the signals;
* :mod:`hfd_sim.processes` — :func:`run_processes`: the supervisor of one process per node
  (:func:`start_node_process`, SIGINT, a bounded wait, then SIGKILL), with the observer node of
  :mod:`hfd_sim.probe` recording the signals from the topics;
* :mod:`hfd_sim.graph_common` — what both share (:class:`SimulationError`, :func:`config_file`,
  :func:`ros_env`, :func:`scenario_parameters`, the recorder node, ``rtf``).

Both return the offline run's JSON keys, assembled by the same function
(:func:`hfd_control.core.simulation.run_metrics`), plus ``rtf`` (simulated seconds per wall
second) and ``backend``.
"""
from __future__ import annotations

from typing import Any, Dict, Optional

from hfd_control.core.choices import PlantKind
from hfd_sim.graph_common import SimulationError, config_file, ros_env, scenario_parameters
from hfd_sim.inprocess import build_nodes, run_inprocess
from hfd_sim.processes import NODE_MODULES, run_processes, start_node_process, stop_processes
from hfd_sim.signals import deferred

__all__ = ['NODE_MODULES', 'SimulationError', 'build_nodes', 'config_file', 'ros_env',
           'run_inprocess', 'run_processes', 'run_ros', 'scenario_parameters',
           'start_node_process', 'stop_processes']


def run_ros(scenario, processes: bool = False, record: Optional[str] = None,
            domain_id: Optional[int] = None, plant: str = 'sim',
            handoff: str = 'intra') -> Dict[str, Any]:
    """``--backend ros [--processes] [--plant sim|cia402] [--handoff intra|dds]``: the
    lock-step node graph; offline keys + ``rtf``. ``plant='cia402'``: the driver node and
    simulated drives (in-process). ``handoff``: how the nodes of one process pass samples
    (``--processes``: always DDS). Under :func:`hfd_sim.signals.stop_on_signals` a
    SIGINT/SIGTERM stops it between two spins."""
    with deferred():
        return _run_ros(scenario, processes, record, domain_id, plant, handoff)


def _run_ros(scenario, processes, record, domain_id, plant, handoff):
    if plant == PlantKind.CIA402:
        if processes:
            raise SimulationError('--plant cia402 runs in one process only (the simulated '
                                  'drives share the python-can virtual bus of the process)')
        out = run_inprocess(scenario, record=record, domain_id=domain_id, plant_kind='cia402',
                            handoff=handoff)
        out['plant'] = 'cia402'
        return out
    if processes:
        return run_processes(scenario, record=record, domain_id=domain_id)
    return run_inprocess(scenario, record=record, domain_id=domain_id, handoff=handoff)
