"""What the two graph runners share: the error, the parameter file, the ROS environment, the
node parameters of a scenario, the recorder node and the graph keys of the run's JSON, and
the check of a ``--record`` path."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Dict, Optional

from hfd_control.core.errors import HfdError
from hfd_control.core.nominal_ch2 import controller_choice


class SimulationError(HfdError, RuntimeError):
    """The node graph stopped before the end of the scenario (the message says why)."""


def config_file() -> str:
    """``config/hfd.yaml``: the repository's, else the installed share/hfd_control one."""
    repo = Path(__file__).resolve().parents[1] / 'config' / 'hfd.yaml'
    if repo.is_file():
        return str(repo)
    from ament_index_python.packages import get_package_share_directory
    return str(Path(get_package_share_directory('hfd_control')) / 'config' / 'hfd.yaml')


def check_new_bag(path: str) -> None:
    """Refuse an existing, non-empty ``--record`` path before the graph starts."""
    from hfd_control.core.errors import ConfigError
    p = Path(path)
    if p.exists() and (not p.is_dir() or any(p.iterdir())):
        raise ConfigError(f'--record {path}: exists and is not an empty directory; a bag needs '
                          'a new (or empty) directory')


def ros_env(domain_id: Optional[int] = None) -> Dict[str, str]:
    """Environment for the graph: localhost discovery (docs/design_basis.md §4), optional domain
    id."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)    # deprecated in Jazzy; it overrides the range
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    return env


def scenario_parameters(sc) -> Dict[str, Any]:
    """The common node parameters that select scenario ``sc`` (see ``params.COMMON``)."""
    limit = sc.saturation.force_limit
    return {'scenario_file': str(sc.source) if Path(str(sc.source)).is_file() else '',
            'allocator': sc.allocator,
            'force_limit_N': 0.0 if limit is None else float(limit),
            'duration_s': 0.0 if sc.duration_s is None else float(sc.duration_s),
            'controller': controller_choice(sc), 'plan': sc.optimal.plan}


def recorder_node(sc, record: str, ctx, intra_process: Any = None):
    """The bag recorder of a run of ``sc`` into directory ``record``, on context ``ctx``
    (``intra_process``: the bus of the graph it shares an executor with, or None)."""
    from hfd_control.nodes.recorder import RecorderNode
    from hfd_control.runs.run_data import run_data
    return RecorderNode(output=record, run_data=run_data(sc), context=ctx,
                        sequence_source='stamp',   # the EventsExecutor passes no message info
                        intra_process=intra_process)


def graph_metrics(sc, metrics: Dict[str, Any], backend: str) -> Dict[str, Any]:
    """``metrics`` (``core.simulation.run_metrics``) with the graph's keys added: ``rtf``
    (simulated seconds per wall second) and ``backend``."""
    wall_s = metrics['wall_s']
    metrics['rtf'] = sc.duration / wall_s if wall_s > 0 else float('inf')
    metrics['backend'] = backend
    return metrics
