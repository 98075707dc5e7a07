"""Scenario files: YAML with units in every key, loaded into frozen dataclasses.

``config/scenarios/thesis_table_3_2.yaml`` (the default) documents every field. Unknown keys,
wrong types and out-of-range values raise :class:`~.errors.ConfigError` naming the field and what
is allowed.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

from .allocator_design import PbDesign
from .choices import NULL_SPACE_ALLOCATORS, AllocatorKind, BoundMethod, SaturationObjective
from .disturbance import DisturbanceConfig, Harmonic
from .errors import ConfigError
from .excitation import ExcitationConfig
from .input_checks import (check_finite_fields, check_finite_tree, check_sampling, check_shapes,
                           read_yaml_file)
from .machine import MachineParams, Mode
from .nominal import PidGains
from .nominal_ch2 import NominalSpec
from .optimal import OptimalDesign
from .plant import MotorParams, PlantParams
from .trajectory import TrajectoryLimits


def _find_default() -> Path:
    here = Path(__file__).resolve()
    candidates = [here.parents[2] / 'config' / 'scenarios' / 'thesis_table_3_2.yaml']
    try:  # installed with colcon: share/hfd_control/config/scenarios
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('hfd_control')) / 'config' /
                          'scenarios' / 'thesis_table_3_2.yaml')
    except Exception:   # noqa: BLE001 - ament index absent or package not installed
        pass
    for c in candidates:
        if c.exists():
            return c
    return candidates[0]


@dataclass(frozen=True)
class SmbDesign:
    kz: float = 1000.0          # allocator speed K_z of eq. (1.15)

    def __post_init__(self):
        if not (math.isfinite(self.kz) and self.kz > 0):
            raise ConfigError(f'allocator.smb.kz must be > 0, got {self.kz!r}')


@dataclass(frozen=True)
class SaturationConfig:
    force_limit: Optional[float] = None   # [N] symmetric |u1|, |u2| bound; None: unconstrained
    lowpass_hz: float = 16.0              # [Hz] bounds apply to the low-passed forces
    horizon_s: float = 0.040              # [s] receding horizon of the correction
    solve_period_s: float = 0.001         # [s] between two solves (>= one sample)
    margin: float = 1.5                   # [N] the bounds are tightened by this much
    objective: str = 'bound'              # a SaturationObjective (see core.saturation)
    calibration_seed_offset: int = 1000   # forecast calibrated on a run with seed + this
    # [N] hard bound on the raw |u1|, |u2| (screw drive, linear motor); None: none. 444 N is what
    # the Roh'lix nut carries without slip (thesis §2.3.1); 1000 N for the linear motor is an
    # assumption of ours (the thesis gives no figure for the IL18-100A3): set your drive's own.
    raw_limit: Optional[Tuple[float, float]] = (444.0, 1000.0)
    #: where the low-passed bound is held: 'handler' (the saturation handler) or 'qp' (inside
    #: the optimal allocator's own optimisation, core.optimal_bound); a BoundMethod
    bound: str = 'handler'

    def __repr__(self) -> str:
        # raw_limit came with issue 9; None (the thesis conditions, and every older bag) is left
        # out so that the scenario_repr of bags recorded before it still matches
        # (bound came with issue 19: its default is left out for the same reason)
        shown = [f.name for f in dataclasses.fields(self)
                 if not (f.name == 'raw_limit' and self.raw_limit is None)
                 and not (f.name == 'bound' and self.bound == BoundMethod.HANDLER)]
        return 'SaturationConfig(' + ', '.join(f'{n}={getattr(self, n)!r}' for n in shown) + ')'

    def __post_init__(self):
        if self.force_limit is not None and not (math.isfinite(self.force_limit)
                                                 and self.force_limit > 0):
            raise ConfigError('saturation.force_limit_N must be > 0 N or null, '
                              f'got {self.force_limit!r}')
        if not (math.isfinite(self.lowpass_hz) and self.lowpass_hz > 0):
            raise ConfigError(f'saturation.lowpass_hz must be > 0 Hz, got {self.lowpass_hz!r}')
        if not (math.isfinite(self.horizon_s) and self.horizon_s > 0):
            raise ConfigError(f'saturation.horizon_s must be > 0 s, got {self.horizon_s!r}')
        if not (math.isfinite(self.solve_period_s) and 0 < self.solve_period_s
                <= self.horizon_s / 2):
            raise ConfigError('saturation.solve_period_s must be > 0 s and <= horizon_s / 2, '
                              f'got {self.solve_period_s!r}')
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ConfigError(f'saturation.margin_N must be >= 0 N, got {self.margin!r}')
        if self.force_limit is not None and self.margin >= self.force_limit:
            raise ConfigError(f'saturation.margin_N must be < force_limit_N '
                              f'({self.force_limit} N), got {self.margin!r}')
        # the plain string (a member passed in would change the repr that bags compare)
        object.__setattr__(self, 'objective',
                           SaturationObjective.check(self.objective, 'saturation.objective'))
        object.__setattr__(self, 'bound', BoundMethod.check(self.bound, 'saturation.bound'))
        if self.raw_limit is not None and not (
                len(self.raw_limit) == 2
                and all(isinstance(x, float) and math.isfinite(x) and x > self.margin
                        for x in self.raw_limit)):
            raise ConfigError('saturation.raw_limit_N must be null or [screw_drive, '
                              f'linear_motor], two numbers > margin_N ({self.margin} N), got '
                              f'{self.raw_limit!r}')
        if self.calibration_seed_offset < 1:
            raise ConfigError('saturation.calibration_seed_offset must be an integer >= 1 (the '
                              'forecast is calibrated on an independent noise seed), '
                              f'got {self.calibration_seed_offset!r}')


@dataclass(frozen=True)
class Scenario:
    """One run: machine, reference, disturbance, controller, allocator, limits, rate, seed."""

    rate_hz: float = 10000.0
    seed: int = 0
    duration_s: Optional[float] = None        # None: end of the move
    allocator: str = 'pb'                     # an AllocatorKind (core.choices)
    plant: PlantParams = field(default_factory=PlantParams)
    motors: MotorParams = field(default_factory=MotorParams)
    trajectory: TrajectoryLimits = field(default_factory=TrajectoryLimits)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    controller: PidGains = field(default_factory=PidGains)
    smb: SmbDesign = field(default_factory=SmbDesign)
    pb: PbDesign = field(default_factory=PbDesign)
    optimal: OptimalDesign = field(default_factory=OptimalDesign)
    saturation: SaturationConfig = field(default_factory=SaturationConfig)
    nominal: NominalSpec = field(default_factory=NominalSpec)   # Ch. 2 FF/FB choice
    # the plant the simulator runs (core.machine); None: the model ``plant`` itself
    machine: Optional[MachineParams] = None
    excitation: Optional[ExcitationConfig] = None   # added to u0 (core.excitation); None: none
    source: str = '<defaults>'

    def __post_init__(self):
        if not (math.isfinite(self.rate_hz) and 10.0 <= self.rate_hz <= 1e6):
            raise ConfigError(f'rate_hz must be in [10, 1e6] Hz, got {self.rate_hz!r}')
        object.__setattr__(self, 'allocator', AllocatorKind.check(self.allocator,
                                                                  'allocator.kind'))
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f'seed must be an integer >= 0, got {self.seed!r}')
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and self.duration_s > 0):
            raise ConfigError(f'duration_s must be > 0 s or null, got {self.duration_s!r}')
        if self.saturation.force_limit is not None and \
                self.allocator not in NULL_SPACE_ALLOCATORS:
            raise ConfigError(
                'saturation.force_limit_N is supported with allocator pb or optimal only, got '
                f'allocator {self.allocator!r}: without an allocator there is no null space to '
                'move force into, and the SMB allocator integrates the applied forces (eq. '
                '1.15), so it would wind up against the correction; use allocator pb or '
                'optimal, or force_limit_N: null')
        if self.saturation.force_limit is not None and \
                self.saturation.bound == BoundMethod.QP and \
                self.allocator != AllocatorKind.OPTIMAL:
            raise ConfigError(
                'saturation.bound qp holds the force limit inside the optimal allocator\'s own '
                f'optimisation and needs allocator optimal, got allocator {self.allocator!r}; '
                'use allocator optimal, or saturation.bound handler')
        raw = self.saturation.raw_limit
        if self.excitation is not None and raw is not None:
            over = [i for i in range(2) if self.excitation.amplitude[i] >= raw[i]]
            if over:
                raise ConfigError(
                    'excitation.amplitude_N ' + ', '.join(
                        f'{self.excitation.amplitude[i]:g} N on u{i + 1}' for i in over)
                    + ' cannot fit under the raw limits saturation.raw_limit_N '
                    f'[{raw[0]:g}, {raw[1]:g}] N: the excited force would be clamped; use '
                    'amplitudes below the raw limits less the move\'s feed-forward')
        check_finite_fields(self)
        check_sampling(self)

    #: fields added after bags were recorded: shown in the repr only when not at their default,
    #: so the scenario_repr of older bags still matches (bag.run_data compares it)
    LATER_FIELDS = {'nominal': NominalSpec(), 'optimal': OptimalDesign(), 'machine': None,
                    'excitation': None}

    def __repr__(self) -> str:
        shown = [f.name for f in dataclasses.fields(self)
                 if f.repr and not (f.name in self.LATER_FIELDS
                                    and getattr(self, f.name) == self.LATER_FIELDS[f.name])]
        return 'Scenario(' + ', '.join(f'{n}={getattr(self, n)!r}' for n in shown) + ')'

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def duration(self) -> float:
        """Run duration [s]: ``duration_s`` or the end of the move."""
        if self.duration_s is not None:
            return self.duration_s
        return self.trajectory.start + self.trajectory.duration

    @property
    def n_steps(self) -> int:
        return int(round(self.duration * self.rate_hz))

    def replace(self, **changes) -> 'Scenario':
        return dataclasses.replace(self, **changes)

    def with_force_limit(self, limit: Optional[float]) -> 'Scenario':
        return self.replace(saturation=dataclasses.replace(self.saturation, force_limit=limit))

    def with_raw_limit(self, limits: Optional[Tuple[float, float]]) -> 'Scenario':
        """The scenario with raw force limits ``[screw_drive, linear_motor]`` [N]; None: the
        thesis conditions (only low-passed forces bounded)."""
        raw = None if limits is None else (float(limits[0]), float(limits[1]))
        return self.replace(saturation=dataclasses.replace(self.saturation, raw_limit=raw))


# ---------------------------------------------------------------------------------------------
# YAML mapping: file key -> (dataclass field, scale to SI)

_PLANT = {'m1_kg': ('m1', 1.0), 'm2_kg': ('m2', 1.0), 'b1_kg_per_s': ('b1', 1.0),
          'b2_kg_per_s': ('b2', 1.0), 'c_kg_per_s': ('c', 1.0), 'k_N_per_um': ('k', 1e6)}
_MOTORS = {'Km1_N_per_sqrtW': ('Km1', 1.0), 'Km2_N_per_sqrtW': ('Km2', 1.0)}
_TRAJ = {'stroke_mm': ('stroke', 1e-3), 'velocity_mm_s': ('velocity', 1e-3),
         'acceleration_mm_s2': ('acceleration', 1e-3), 'jerk_mm_s3': ('jerk', 1e-3),
         'snap_mm_s4': ('snap', 1e-3), 'start_s': ('start', 1.0)}
_DIST = {'dc_N': ('dc', 1.0), 'noise_sigma_N': ('noise_sigma', 1.0),
         'noise_cutoff_hz': ('noise_cutoff', 1.0), 't_on_s': ('t_on', 1.0),
         't_off_s': ('t_off', 1.0)}
_HARM = {'amplitude_N': ('amplitude', 1.0), 'frequency_hz': ('frequency', 1.0),
         'phase_rad': ('phase', 1.0)}
_PID = {'kp_N_per_m': ('kp', 1.0), 'ki_N_per_m_s': ('ki', 1.0), 'kd_N_s_per_m': ('kd', 1.0),
        'tf_s': ('tf', 1.0)}
_SMB = {'kz': ('kz', 1.0)}
_PB = {'hv_order': ('hv_order', None), 'hv_cutoff_hz': ('hv_cutoff_hz', 1.0),
       'omega0_hz': ('omega0_hz', 1.0), 'zeta': ('zeta', 1.0), 'epsilon_rad_s': ('epsilon', 1.0),
       'k_al': ('k_al', 1.0), 'gain_margin': ('gain_margin', 1.0), 'h0_order': ('h0_order', None),
       'h0_cutoff_hz': ('h0_cutoff_hz', 1.0), 'use_ff': ('use_ff', bool),
       'use_fb': ('use_fb', bool), 'anti_windup': ('anti_windup', bool)}
_SAT = {'force_limit_N': ('force_limit', 1.0), 'lowpass_hz': ('lowpass_hz', 1.0),
        'horizon_s': ('horizon_s', 1.0), 'solve_period_s': ('solve_period_s', 1.0),
        'margin_N': ('margin', 1.0), 'objective': ('objective', str),
        'calibration_seed_offset': ('calibration_seed_offset', None),
        'raw_limit_N': ('raw_limit', 'pair'), 'bound': ('bound', str)}
_OPT = {'epsilon': ('epsilon', 1.0), 'window_s': ('window_s', 1.0),
        'reidentify_s': ('reidentify_s', 1.0), 'max_harmonics': ('max_harmonics', None),
        'peak_ratio': ('peak_ratio', 1.0), 'max_frequency_hz': ('max_frequency_hz', 1.0),
        'dc_drift': ('dc_drift', 1.0), 'harmonic_drift_hz': ('harmonic_drift_hz', 1.0),
        'u0_tolerance_N': ('u0_tolerance_N', 1.0), 'min_force_N': ('min_force_N', 1.0),
        'forecast': ('forecast', str), 'controller_order': ('controller_order', None),
        'controller_memory_s': ('controller_memory_s', 1.0),
        'controller_reidentify_s': ('controller_reidentify_s', 1.0),
        'controller_fit_delay_s': ('controller_fit_delay_s', 1.0),
        'reidentify_delay_s': ('reidentify_delay_s', 1.0), 'plan': ('plan', str),
        'hold_order': ('hold_order', None)}


_MODE = {'frequency_hz': ('frequency_hz', 1.0), 'damping_ratio': ('damping_ratio', 1.0),
         'mass_kg': ('mass_kg', 1.0), 'body': ('body', str)}
_EXCITATION = {'amplitude_N': ('amplitude', 'pair'), 'clock_samples': ('clock_samples', None),
               't_on_s': ('t_on', 1.0), 't_off_s': ('t_off', 1.0), 'seed': ('seed', None)}
#: machine: any of plant's keys (missing = the model's value) plus these
_MACHINE_EXTRA = ('modes', 'coulomb_N', 'current_loop_hz')


def _machine(data: Any, model: PlantParams) -> Optional[MachineParams]:
    """``machine:`` (core.machine): the model's parameters where it gives none."""
    if data is None:
        return None
    if not isinstance(data, dict):
        raise ConfigError('machine must be a mapping of plant keys and '
                          f'{", ".join(_MACHINE_EXTRA)}, got {type(data).__name__}')
    allowed = sorted(set(_PLANT) | set(_MACHINE_EXTRA))
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ConfigError(f'machine: unknown key(s) {", ".join(unknown)}; allowed: '
                          f'{", ".join(allowed)}')
    given = {key: data[key] for key in _PLANT if key in data}
    parts = _section(given, 'machine', _PLANT, dict)
    for key, (name, scale) in _PLANT.items():
        if name in parts and not parts[name] > 0:
            raise ConfigError(f'machine.{key} must be > 0, got {parts[name] / scale!r}')
    plant = dataclasses.replace(model, **parts) if parts else model
    modes = data.get('modes')
    if modes is None:
        modes = []
    if not isinstance(modes, list):
        raise ConfigError('machine.modes must be a list of {frequency_hz, damping_ratio, '
                          f'mass_kg, body}}, got {modes!r:.60}')
    for i, mode in enumerate(modes):
        missing = [k for k in ('frequency_hz', 'damping_ratio')
                   if not isinstance(mode, dict) or k not in mode]
        if missing:
            raise ConfigError(f'machine.modes[{i}] needs {", ".join(missing)} (mass_kg is '
                              f'optional), got {mode!r:.60}')
    kw: Dict[str, Any] = {'plant': plant,
                          'modes': tuple(_section(m, f'machine.modes[{i}]', _MODE, Mode)
                                         for i, m in enumerate(modes))}
    for key, name in (('coulomb_N', 'coulomb'), ('current_loop_hz', 'current_loop_hz')):
        if data.get(key) is not None:
            value = _number(data[key])
            if value is None:
                raise ConfigError(f'machine.{key} must be a number, got {data[key]!r}')
            kw[name] = value
    return MachineParams(**kw)


_NOMINAL = ('feedforward', 'k_ff', 'feedback', 'gains', 'K')


def _nominal_spec(data: Dict[str, Any]) -> NominalSpec:
    """``controller.{feedforward, k_ff, feedback, gains, K}`` (thesis Ch. 2, core.nominal_ch2)."""
    kw: Dict[str, Any] = {}
    for key in ('feedforward', 'feedback', 'gains'):
        if key in data:
            if not isinstance(data[key], str):
                raise ConfigError(f'controller.{key} must be a string, got {data[key]!r}')
            kw[key] = data[key]
    if 'k_ff' in data:
        value = _number(data['k_ff'])
        if value is None:
            raise ConfigError(f'controller.k_ff must be a number, got {data["k_ff"]!r}')
        kw['k_ff'] = value
    if data.get('K') is not None:
        K = data['K']
        rows = K if isinstance(K, list) else None
        vals = [[_number(x) for x in r] for r in rows if isinstance(r, list)] if rows else []
        if len(vals) != 2 or any(len(r) != 5 or None in r for r in vals):
            raise ConfigError('controller.K must be a 2x5 list of numbers (eq. 2.32, rows u1, u2 '
                              f'over [∫z2, z1, z2, ż1, ż2]), got {K!r}')
        kw['K'] = tuple(tuple(r) for r in vals)
    return NominalSpec(**kw)


def _number(value):
    """A float from a YAML scalar; PyYAML reads ``1e6`` (no dot) as a string, accept it."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return None


def _section(data: Any, where: str, table: Dict[str, tuple], cls, nullable=()):
    if data is None:
        return cls()
    if not isinstance(data, dict):
        raise ConfigError(f'{where} must be a mapping, got {type(data).__name__}')
    unknown = sorted(set(data) - set(table))
    if unknown:
        raise ConfigError(f'{where}: unknown key(s) {", ".join(unknown)}; allowed: '
                          f'{", ".join(sorted(table))}')
    kwargs = {}
    for key, value in data.items():
        name, scale = table[key]
        if value is None and key in nullable:
            kwargs[name] = None
        elif scale is bool:
            if not isinstance(value, bool):
                raise ConfigError(f'{where}.{key} must be true or false, got {value!r}')
            kwargs[name] = value
        elif scale is str:
            if not isinstance(value, str):
                raise ConfigError(f'{where}.{key} must be a string, got {value!r}')
            kwargs[name] = value
        elif scale == 'pair':
            pair = [_number(x) for x in value] if isinstance(value, list) else None
            if pair is None or len(pair) != 2 or any(x is None for x in pair):
                raise ConfigError(f'{where}.{key} must be null or a list of two numbers '
                                  f'[screw_drive, linear_motor], got {value!r}')
            kwargs[name] = (float(pair[0]), float(pair[1]))
        elif scale is None:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f'{where}.{key} must be an integer, got {value!r}')
            kwargs[name] = value
        else:
            value = _number(value)
            if value is None:
                raise ConfigError(f'{where}.{key} must be a number, got {data[key]!r}')
            kwargs[name] = float(value) * scale
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f'{where}: {exc}') from None


def scenario_from_dict(data: Dict[str, Any], source: str = '<dict>') -> Scenario:
    """Build a :class:`Scenario` from the YAML mapping (see the default file for the fields)."""
    if not isinstance(data, dict):
        raise ConfigError(f'{source}: a scenario must be a mapping, got {type(data).__name__}')
    check_shapes(data, source)
    check_finite_tree(data)
    top = {'rate_hz', 'seed', 'duration_s', 'plant', 'motors', 'trajectory', 'disturbance',
           'controller', 'allocator', 'saturation', 'description', 'base', 'machine',
           'excitation'}
    unknown = sorted(set(data) - top)
    if unknown:
        raise ConfigError(f'{source}: unknown key(s) {", ".join(unknown)}; allowed: '
                          f'{", ".join(sorted(top))}')
    dist = dict(data.get('disturbance') or {})
    harmonics = dist.pop('harmonics', None)
    dcfg = _section(dist, 'disturbance', _DIST, DisturbanceConfig)
    if harmonics is not None:
        if not isinstance(harmonics, list):
            raise ConfigError('disturbance.harmonics must be a list of '
                              '{amplitude_N, frequency_hz, phase_rad}')
        hs = tuple(_section(h, f'disturbance.harmonics[{i}]', _HARM, Harmonic)
                   for i, h in enumerate(harmonics))
        dcfg = dataclasses.replace(dcfg, harmonics=hs)
    alloc = dict(data.get('allocator') or {})
    unknown = sorted(set(alloc) - {'kind', 'smb', 'pb', 'optimal'})
    if unknown:
        raise ConfigError(f'allocator: unknown key(s) {", ".join(unknown)}; '
                          'allowed: kind, optimal, pb, smb')
    ctrl = dict(data.get('controller') or {})
    nominal = _nominal_spec({key: ctrl.pop(key) for key in _NOMINAL if key in ctrl})
    model = _section(data.get('plant'), 'plant', _PLANT, PlantParams)
    kw: Dict[str, Any] = dict(
        nominal=nominal,
        plant=model,
        machine=_machine(data.get('machine'), model),
        excitation=None if data.get('excitation') is None else _section(
            data['excitation'], 'excitation', _EXCITATION, ExcitationConfig),
        motors=_section(data.get('motors'), 'motors', _MOTORS, MotorParams),
        trajectory=_section(data.get('trajectory'), 'trajectory', _TRAJ, TrajectoryLimits),
        disturbance=dcfg,
        controller=_section(ctrl or None, 'controller', _PID, PidGains),
        smb=_section(alloc.get('smb'), 'allocator.smb', _SMB, SmbDesign),
        pb=_section(alloc.get('pb'), 'allocator.pb', _PB, PbDesign, nullable=('k_al',)),
        optimal=_section(alloc.get('optimal'), 'allocator.optimal', _OPT, OptimalDesign),
        saturation=_section(data.get('saturation'), 'saturation', _SAT, SaturationConfig,
                            nullable=('force_limit_N', 'raw_limit_N')),
        source=source,
    )
    if 'kind' in alloc:
        kw['allocator'] = alloc['kind']
    for key, kind in (('rate_hz', float), ('seed', int), ('duration_s', float)):
        if key in data and data[key] is not None:
            value = data[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    (kind is int and not isinstance(value, int)):
                raise ConfigError(f'{key} must be {"an integer" if kind is int else "a number"}, '
                                  f'got {value!r}')
            kw[key] = kind(value)
    return Scenario(**kw)


def _merge(base: Dict[str, Any], over: Dict[str, Any]) -> Dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _read_with_base(p: Path, chain) -> Dict[str, Any]:
    """The mapping of file ``p``; a ``base: FILE`` key (relative to ``p``) is read first and
    overridden key by key (mappings merge, lists and scalars replace)."""
    if p.resolve() in chain:
        raise ConfigError(f'{p}: circular base: ' + ' -> '.join(str(c) for c in chain))
    data = read_yaml_file(p) or {}
    if not isinstance(data, dict):
        raise ConfigError(f'{p}: a scenario must be a mapping, got {type(data).__name__}')
    base = data.pop('base', None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ConfigError(f'{p}: base must be a file name, got {base!r}')
    return _merge(_read_with_base(p.parent / base, chain + (p.resolve(),)), data)


def load_scenario(path=None, allocator: Optional[str] = None,
                  force_limit: Optional[float] = None, **overrides) -> Scenario:
    """Load a scenario file (default ``config/scenarios/thesis_table_3_2.yaml``).

    ``allocator`` and ``force_limit`` [N] override the file; other keyword arguments replace
    top-level fields (``rate_hz``, ``seed``, ``duration_s``). Data only: the file's shapes,
    values and sampling are checked, but no block is designed; the design checks (stability of
    the nominal and the allocator loop) are :func:`~.factory.check_design`, the explicit
    step every entry point runs before it builds a run.
    """
    p = Path(path) if path is not None else _find_default()
    sc = scenario_from_dict(_read_with_base(p, ()), str(p))
    if allocator is not None:
        sc = sc.replace(allocator=allocator)
    if force_limit is not None:
        sc = sc.with_force_limit(force_limit)
    if overrides:
        sc = sc.replace(**overrides)
    return sc
