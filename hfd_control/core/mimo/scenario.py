"""Scenario files for a generic over-actuated LTI plant (``plant.kind: lti``).

See ``config/scenarios/thesis_4_4_step.yaml`` for every field. Matrices are nested lists;
``R`` is a list (its diagonal) or a full matrix. The disturbance enters as ``G_d = G(:, j)``
(``plant.disturbance_input: u<j>``) or through explicit ``plant.Bd`` / ``plant.Dd``.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Dict

import numpy as np

from ..choices import PlantModel
from ..errors import ConfigError
from ..input_checks import read_yaml_file
from .design import MimoPbDesign
from .nominal import LqgDesign


def _matrix(value, where: str, shape=None) -> np.ndarray:
    try:
        M = np.atleast_2d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(f'{where} must be a matrix of numbers (nested lists), got {value!r}')
    if M.ndim != 2 or not np.all(np.isfinite(M)):
        raise ConfigError(f'{where} must be a finite 2-D matrix, got {value!r}')
    if shape is not None and M.shape != shape:
        raise ConfigError(f'{where} must be {shape[0]}x{shape[1]}, got {M.shape[0]}x{M.shape[1]}')
    return M


def _number(value, where: str, positive=True) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{where} must be a number, got {value!r}')
    if not np.isfinite(x) or (positive and x <= 0):
        raise ConfigError(f'{where} must be a finite number{" > 0" if positive else ""}, '
                          f'got {value!r}')
    return x


@dataclass(frozen=True)
class LtiPlant:
    """``ẋ = A x + B u + B_d d``, ``y = C x + D u + D_d d``; energy ``∫ uᵀ R u dt`` (eq. 4.5)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Bd: np.ndarray
    Dd: np.ndarray
    R: np.ndarray

    @property
    def n_u(self) -> int:
        return self.B.shape[1]

    @property
    def n_y(self) -> int:
        return self.C.shape[0]

    def dcgain(self) -> np.ndarray:
        return self.C @ np.linalg.solve(-self.A, self.B) + self.D


@dataclass(frozen=True)
class DisturbanceProfile:
    """``d(t)``: ``step`` (``amplitude`` for t ≥ 0) or ``sine`` (``amplitude sin(2π f t)``)."""

    kind: str = 'step'
    amplitude: float = 1.0
    frequency_hz: float = 1.0

    def __post_init__(self):
        if self.kind not in ('step', 'sine'):
            raise ConfigError(f"disturbance.kind must be 'step' or 'sine', got {self.kind!r}")

    def sample(self, t: np.ndarray) -> np.ndarray:
        if self.kind == 'step':
            return self.amplitude * np.ones_like(t)
        return self.amplitude * np.sin(2 * np.pi * self.frequency_hz * t)


@dataclass(frozen=True)
class LtiScenario:
    """A generic over-actuated LTI plant, its nominal controller and the allocators."""

    name: str
    plant: LtiPlant
    disturbance: DisturbanceProfile
    dt: float                      # [s]
    duration: float                # [s]
    steady_window: float           # [s] the last part of the run that counts as steady state
    nominal: LqgDesign
    smb_kz: float
    pb: MimoPbDesign = field(default_factory=MimoPbDesign)

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))


def _input_index(value, n_u: int, where: str) -> int:
    if isinstance(value, str) and value.startswith('u') and value[1:].isdigit():
        j = int(value[1:])
    elif isinstance(value, int):
        j = value
    else:
        raise ConfigError(f"{where} must be an input name 'u1'..'u{n_u}', got {value!r}")
    if not 1 <= j <= n_u:
        raise ConfigError(f"{where} must be an input name 'u1'..'u{n_u}', got {value!r}")
    return j - 1


def _known(data: Dict[str, Any], where: str, allowed) -> None:
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ConfigError(f'{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}')


def scenario_from_dict(data: Dict[str, Any], source: str = '<dict>') -> LtiScenario:
    """Validate a parsed YAML mapping (see the module docstring)."""
    if not isinstance(data, dict):
        raise ConfigError(f'{source}: a scenario must be a mapping, got {type(data).__name__}')
    _known(data, source, ('name', 'plant', 'disturbance', 'run', 'nominal', 'allocator'))
    p = data.get('plant') or {}
    _known(p, 'plant', ('kind', 'A', 'B', 'C', 'D', 'R', 'Bd', 'Dd', 'disturbance_input'))
    if p.get('kind') != PlantModel.LTI:
        raise ConfigError(f"plant.kind must be 'lti' for this runner, got {p.get('kind')!r}")
    A = _matrix(p.get('A'), 'plant.A')
    n = A.shape[0]
    if A.shape != (n, n):
        raise ConfigError(f'plant.A must be square, got {A.shape[0]}x{A.shape[1]}')
    if np.any(np.linalg.eigvals(A).real >= 0):
        raise ConfigError(f'plant.A must be Hurwitz (the allocators assume a stable plant, '
                          f'§4.4, Theorem 1), eigenvalues {np.linalg.eigvals(A).tolist()}')
    B = _matrix(p.get('B'), 'plant.B')
    if B.shape[0] != n:
        raise ConfigError(f'plant.B must have {n} rows, got {B.shape[0]}')
    nu = B.shape[1]
    C = _matrix(p.get('C'), 'plant.C')
    if C.shape[1] != n:
        raise ConfigError(f'plant.C must have {n} columns, got {C.shape[1]}')
    ny = C.shape[0]
    if nu <= ny:
        raise ConfigError(f'plant.B must have more inputs than plant.C has outputs '
                          f'(over-actuated), got n_u = {nu}, n_y = {ny}')
    D = _matrix(p.get('D', np.zeros((ny, nu))), 'plant.D', (ny, nu))
    Rv = p.get('R')
    Rm = np.asarray(Rv, dtype=float) if Rv is not None else None
    if Rm is None or Rm.ndim not in (1, 2):
        raise ConfigError(f'plant.R must be a list of {nu} weights or a {nu}x{nu} matrix, '
                          f'got {Rv!r}')
    R = np.diag(Rm) if Rm.ndim == 1 else Rm
    if R.shape != (nu, nu) or not np.allclose(R, R.T) or np.any(np.linalg.eigvalsh(R) <= 0):
        raise ConfigError(f'plant.R must be symmetric positive definite {nu}x{nu}, got {Rv!r}')
    if 'Bd' in p:
        Bd = _matrix(p['Bd'], 'plant.Bd')
        if Bd.shape[0] != n:
            raise ConfigError(f'plant.Bd must have {n} rows, got {Bd.shape[0]}')
        Dd = _matrix(p.get('Dd', np.zeros((ny, Bd.shape[1]))), 'plant.Dd', (ny, Bd.shape[1]))
    else:
        j = _input_index(p.get('disturbance_input', 'u1'), nu, 'plant.disturbance_input')
        Bd, Dd = B[:, [j]], D[:, [j]]
    if Bd.shape[1] != 1:
        raise ConfigError(f'plant.Bd must have one column (one disturbance), got {Bd.shape[1]}')
    plant = LtiPlant(A, B, C, D, Bd, Dd, R)
    dist = data.get('disturbance') or {}
    _known(dist, 'disturbance', ('kind', 'amplitude', 'frequency_hz'))
    profile = DisturbanceProfile(kind=dist.get('kind', 'step'),
                                 amplitude=_number(dist.get('amplitude', 1.0),
                                                   'disturbance.amplitude', positive=False),
                                 frequency_hz=_number(dist.get('frequency_hz', 1.0),
                                                      'disturbance.frequency_hz'))
    run = data.get('run') or {}
    _known(run, 'run', ('dt_s', 'duration_s', 'steady_window_s'))
    dt = _number(run.get('dt_s', 1e-4), 'run.dt_s')
    duration = _number(run.get('duration_s', 60.0), 'run.duration_s')
    window = _number(run.get('steady_window_s', 10.0), 'run.steady_window_s')
    if window > duration:
        raise ConfigError(f'run.steady_window_s must be <= run.duration_s ({duration}), '
                          f'got {window}')
    nom = dict(data.get('nominal') or {})
    _known(nom, 'nominal', ('kind',) + tuple(f.name for f in fields(LqgDesign)))
    if nom.pop('kind', 'lqg') != 'lqg':
        raise ConfigError("nominal.kind must be 'lqg'")
    if 'inputs' in nom:
        nom['inputs'] = tuple(_input_index(v, nu, 'nominal.inputs') for v in nom['inputs'])
    for key in ('q_y', 'q_i', 'process_noise', 'state_noise', 'measurement_noise'):
        if key in nom:
            nom[key] = _number(nom[key], f'nominal.{key}')
    if 'r' in nom:
        nom['r'] = tuple(_number(v, 'nominal.r') for v in nom['r'])
    lqg = LqgDesign(**nom)
    alloc = data.get('allocator') or {}
    _known(alloc, 'allocator', ('smb', 'pb'))
    smb = alloc.get('smb') or {}
    _known(smb, 'allocator.smb', ('kz',))
    kz = _number(smb.get('kz', 1.0), 'allocator.smb.kz')
    pbd = dict(alloc.get('pb') or {})
    _known(pbd, 'allocator.pb', tuple(f.name for f in fields(MimoPbDesign)))
    for key, value in pbd.items():
        pbd[key] = (int(value) if key == 'prefilter_order'
                    else _number(value, f'allocator.pb.{key}'))
    return LtiScenario(name=str(data.get('name', Path(source).stem)), plant=plant,
                       disturbance=profile, dt=dt, duration=duration, steady_window=window,
                       nominal=lqg, smb_kz=kz, pb=MimoPbDesign(**pbd))


def load_scenario(path) -> LtiScenario:
    """Read and validate a scenario file, through the same hardened YAML entry as the feed-drive
    scenarios (:func:`~hfd_control.core.input_checks.read_yaml_file`: a key given twice, a
    directory, a binary or non-UTF-8 file, a file over its size limit are refused)."""
    p = Path(path)
    return scenario_from_dict(read_yaml_file(p), str(p))


def is_lti_file(path) -> bool:
    """Whether ``path`` is a scenario file with ``plant.kind: lti`` (False if it cannot be read:
    the loader of the other kind reports that, with the same reader's message)."""
    try:
        data = read_yaml_file(Path(path))
    except ConfigError:
        return False
    return isinstance(data, dict) and isinstance(data.get('plant'), dict) and \
        data['plant'].get('kind') == PlantModel.LTI
