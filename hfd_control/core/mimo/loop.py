"""The MIMO loop sample by sample, in the order of the lock-step node graph (thesis §4.4).

Sample ``k`` (each step one node of the graph, ``hfd_sim.lti_graph``)::

    y[k]  = C x[k] + D_d d[k]           plant_sim      (LtiPlantBlock.output)
    u0[k] = C_c x_c[k]; x_c ← y[k]      controller     (LqgControllerBlock.step, strictly proper)
    Δu[k] = allocator.output()           allocator      (strictly proper)
    u[k]  = u0[k] + Δu[k]; allocator.update(u[k])
    x[k+1] = A x[k] + B u[k] + B_d d[k]  plant_sim      (LtiPlantBlock.update)

:func:`run_per_sample` is the offline reference the graph must equal (it calls the same blocks
in the same order on the same float64 values, so the graph gives it bit for bit).
:func:`hfd_control.core.mimo.simulation.simulate` runs the same loop as one composite matrix
per sample — the same values summed in another order: they agree to rounding (none, SMB:
1e-9 relative; PB: 1e-6 relative, the H∞ filter's quasi-integrators amplify rounding; see
``test/core/test_mimo_blocks.py``).

The plant must have ``D = 0`` on ``u``: ``y[k]`` goes out before ``u[k]`` is known.
Channel names of the signals (``u1..un``, ``y1..ym``, ``u_D1..u_Dr``) come from
:func:`channel_names`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, NamedTuple, Optional, Tuple

import numpy as np

from ..errors import ConfigError
from .blocks import make_allocator
from .simulation import ALLOCATORS, Block, MimoSystem


class Channels(NamedTuple):
    """Channel names of the loop's signals (the ``JointState`` names on the wire)."""

    inputs: Tuple[str, ...]    # u1..un: u, u0 and Δu [input units]
    outputs: Tuple[str, ...]   # y1..ym: y [output units]
    proxy: Tuple[str, ...]     # u_D1..u_Dr: the proxy u_D = [β_p, −β_r] u [√W]


def channel_names(n_u: int, n_y: int, n_r: int) -> Channels:
    """``u1..u<n_u>``, ``y1..y<n_y>``, ``u_D1..u_D<n_r>`` (the scenario's ``u<j>`` numbering)."""
    return Channels(tuple(f'u{i + 1}' for i in range(n_u)),
                    tuple(f'y{i + 1}' for i in range(n_y)),
                    tuple(f'u_D{i + 1}' for i in range(n_r)))


def system_channels(system: MimoSystem) -> Channels:
    """:func:`channel_names` of a designed system (``n_r`` rows of its proxy)."""
    p = system.scenario.plant
    return channel_names(p.n_u, p.n_y, system.beta.C.shape[0])


class LtiPlantBlock:
    """The sampled plant (ZOH) with inputs ``[u; d]``: ``output(d)`` gives ``y[k]`` before
    ``u[k]`` is known, ``update(u, d)`` advances to ``k+1``."""

    def __init__(self, plant: Block, n_u: int):
        if np.any(plant.D[:, :n_u] != 0.0):
            raise ConfigError(f'the per-sample loop (lock-step graph) needs plant.D = 0: y[k] '
                              f'is published before u[k] is known; got D = '
                              f'{plant.D[:, :n_u].tolist()}')
        self.A, self.B, self.C = plant.A, plant.B, plant.C
        self.Dd = plant.D[:, n_u:]
        self.n_u = n_u
        self.x = np.zeros(plant.n)
        self._ud = np.zeros(n_u + 1)

    def output(self, d: float) -> np.ndarray:
        """``y[k] = C x[k] + D_d d[k]``."""
        return self.C @ self.x + self.Dd[:, 0] * d

    def update(self, u, d: float) -> None:
        """``x[k+1] = A x[k] + B [u[k]; d[k]]``."""
        ud = self._ud
        ud[:self.n_u] = u
        ud[self.n_u] = d
        self.x = self.A @ self.x + self.B @ ud

    def reset(self) -> None:
        self.x = np.zeros_like(self.x)


class LqgControllerBlock:
    """The nominal LQG (``nominal.lqg_controller``, strictly proper): ``step(y)`` returns
    ``u0[k] = C_c x_c[k]``, then ``x_c[k+1] = A_c x_c[k] + B_c y[k]``."""

    def __init__(self, controller: Block):
        if np.any(controller.D != 0.0):
            raise ConfigError('the nominal controller must be strictly proper (D_c = 0)')
        self.A, self.B, self.C = controller.A, controller.B, controller.C
        self.x = np.zeros(controller.n)

    def step(self, y) -> np.ndarray:
        u0 = self.C @ self.x
        self.x = self.A @ self.x + self.B @ np.asarray(y, dtype=float)
        return u0

    def reset(self) -> None:
        self.x = np.zeros_like(self.x)


@dataclass
class MimoLoop:
    """The blocks of one run (allocator ``kind``); a node of the graph takes its block."""

    system: MimoSystem
    kind: str
    plant: Any          # LtiPlantBlock (or a recording wrapper of it)
    controller: Any     # LqgControllerBlock
    allocator: Any      # blocks.Mimo*Allocator
    disturbance: np.ndarray   # d[k], n_steps samples
    channels: Channels
    n_steps: int

    @property
    def scenario(self):
        return self.system.scenario


def build_mimo_loop(system: MimoSystem, kind: str, n_steps: Optional[int] = None) -> MimoLoop:
    """Fresh blocks (zero state) of the loop with allocator ``kind`` ('none', 'smb', 'pb')."""
    if kind not in ALLOCATORS:
        raise ConfigError(f'allocator must be one of {", ".join(ALLOCATORS)} for an lti plant, '
                          f'got {kind!r}')
    sc = system.scenario
    n = sc.n_steps if n_steps is None else int(n_steps)
    if n < 1:
        raise ConfigError(f'the run needs at least one sample, got {n}')
    d = sc.disturbance.sample(np.arange(n) * sc.dt)
    return MimoLoop(system, kind, LtiPlantBlock(system.plant, sc.plant.n_u),
                    LqgControllerBlock(system.controller), make_allocator(system, kind), d,
                    system_channels(system), n)


def run_per_sample(loop: MimoLoop) -> Dict[str, np.ndarray]:
    """The offline reference of the graph (module docstring), from the loop's current state:
    ``t`` [s], ``d``, ``y``, ``u0``, ``du``, ``u`` and, for PB, ``u_D`` (the allocator's proxy
    [√W]), one row per sample."""
    n, sc = loop.n_steps, loop.scenario
    nu, ny, nr = len(loop.channels.inputs), len(loop.channels.outputs), len(loop.channels.proxy)
    out = {'y': np.empty((n, ny)), 'u0': np.empty((n, nu)), 'du': np.empty((n, nu)),
           'u': np.empty((n, nu))}
    plant, ctrl, alloc, d = loop.plant, loop.controller, loop.allocator, loop.disturbance
    has_proxy = hasattr(alloc, 'proxy')
    if has_proxy:
        out['u_D'] = np.empty((n, nr))
    for k in range(n):
        y = plant.output(d[k])
        u0 = ctrl.step(y)
        du = alloc.output()
        u = u0 + du
        alloc.update(u)
        plant.update(u, d[k])
        out['y'][k], out['u0'][k], out['du'][k], out['u'][k] = y, u0, du, u
        if has_proxy:
            out['u_D'][k] = alloc.proxy
    out['t'] = np.arange(n) * sc.dt
    out['d'] = d
    return out


def proxy_of(system: MimoSystem, u: np.ndarray) -> np.ndarray:
    """``u_D = [β_p, −β_r] u`` [√W] of a recorded input sequence (from rest), one row per
    sample: the proxy of a run whose allocator has none (none, SMB)."""
    b = system.beta
    x = np.zeros(b.n)
    out = np.empty((len(u), b.C.shape[0]))
    for k, uk in enumerate(u):
        out[k] = b.C @ x + b.D @ uk
        x = b.A @ x + b.B @ uk
    return out


def loop_metrics(system: MimoSystem, run: Dict[str, np.ndarray],
                 ref_y: np.ndarray) -> Dict[str, object]:
    """Table 4.1's columns of a run (``simulation.metrics``; ``u_D`` from :func:`proxy_of`
    when the run has none), ``max_dy`` against ``ref_y``."""
    from .simulation import metrics
    if 'u_D' not in run:
        run = dict(run, u_D=proxy_of(system, run['u']))
    sc = system.scenario
    return metrics(run, ref_y, sc.plant.R, min(sc.steady_window, len(run['u']) * sc.dt), sc.dt)
