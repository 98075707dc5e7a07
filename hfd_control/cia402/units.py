"""Drive units on the bus ↔ SI units on our side, from the documented ``config/cia402.yaml``.

CiA 402 scales target torque 0x6071 and torque actual 0x6077 in per mille of the motor rated
torque 0x6076 (mN m; mN for a linear motor), and position actual 0x6064 / velocity actual 0x606C
in position units, here the raw encoder counts (counts, counts/s). The HFD values (thesis
§2.3.1): screw lead ``l = 5 mm``, rotary encoder 157 µrad (= 2π/40000), linear encoder 0.08 µm.

Screw drive: ``u1 [N] = T [N m] · 2π / l`` (the thesis converts Km1 with the same factor, §2.3.2);
``z1 [m] = counts · l / counts_per_rev``. Linear motor: ``u2 [N]`` directly, ``z2 = counts · res``.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Tuple

import yaml

from .errors import UnitsConfigError

INT16_MAX = 32767


def _finite_positive(where: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UnitsConfigError(f'{where} must be a number > 0, got {value!r}') from None
    if not (math.isfinite(v) and v > 0):
        raise UnitsConfigError(f'{where} must be a finite number > 0, got {value!r}')
    return v


@dataclass(frozen=True)
class AxisUnits:
    """Scaling of one drive axis between SI and CiA 402 drive units.

    ``kind`` 'rotary' (screw drive: rated torque [N m], lead [m], counts per motor revolution)
    or 'linear' (linear motor: rated force [N], encoder resolution [m/count]).
    """

    name: str                       # joint name on our side ('screw_drive' / 'linear_motor')
    node_id: int                    # CANopen node id 1..127
    kind: str                       # 'rotary' | 'linear'
    rated: float                    # [N m] rotary or [N] linear: the value of 0x6076 in SI
    force_limit_N: float            # [N] |u| held on every sample, also written to 0x6072
    polarity: int = 1               # +1 / −1: positive force and position along +z on the bus
    lead_m: float = 0.0             # [m/rev] rotary only
    counts_per_rev: int = 0         # [counts/rev] rotary only
    resolution_m: float = 0.0       # [m/count] linear only

    def __post_init__(self):
        where = f'axes.{self.name}'
        if not (isinstance(self.node_id, int) and 1 <= self.node_id <= 127):
            raise UnitsConfigError(f'{where}.node_id must be an integer 1..127, '
                                   f'got {self.node_id!r}')
        if self.kind not in ('rotary', 'linear'):
            raise UnitsConfigError(f"{where}.kind must be 'rotary' or 'linear', "
                                   f'got {self.kind!r}')
        if self.polarity not in (1, -1):
            raise UnitsConfigError(f'{where}.polarity must be 1 or -1, got {self.polarity!r}')
        _finite_positive(f'{where}.rated', self.rated)
        _finite_positive(f'{where}.force_limit_N', self.force_limit_N)
        if self.kind == 'rotary':
            _finite_positive(f'{where}.lead_m', self.lead_m)
            if not (isinstance(self.counts_per_rev, int) and self.counts_per_rev > 0):
                raise UnitsConfigError(f'{where}.counts_per_rev must be an integer > 0, '
                                       f'got {self.counts_per_rev!r}')
        else:
            _finite_positive(f'{where}.resolution_m', self.resolution_m)
        if self.force_limit_N / self.force_per_count > INT16_MAX:
            raise UnitsConfigError(f'{where}.force_limit_N = {self.force_limit_N} N exceeds the '
                                   f'INTEGER16 range of 0x6071 ({INT16_MAX} per mille)')

    # -- scale factors ------------------------------------------------------------------
    @property
    def force_per_count(self) -> float:
        """[N] force of one per-mille step of 0x6071 (the force quantum)."""
        if self.kind == 'rotary':
            return self.rated / 1000.0 * 2.0 * math.pi / self.lead_m
        return self.rated / 1000.0

    @property
    def metres_per_count(self) -> float:
        """[m] table-side travel of one count of 0x6064 (the position quantum)."""
        if self.kind == 'rotary':
            return self.lead_m / self.counts_per_rev
        return self.resolution_m

    @property
    def rated_drive_units(self) -> int:
        """The value of 0x6076: [mN m] rotary, [mN] linear."""
        return int(round(self.rated * 1000.0))

    @property
    def max_torque_per_mille(self) -> int:
        """0x6072 written at start-up: the force limit in per mille of rated (rounded down)."""
        return int(math.floor(self.force_limit_N / self.force_per_count))

    # -- conversions ----------------------------------------------------------------------
    def force_to_drive(self, force_N: float) -> int:
        """[N] → 0x6071 [per mille], rounded to nearest and clipped to the force limit."""
        counts = round(self.polarity * force_N / self.force_per_count)
        lim = self.max_torque_per_mille
        return max(-lim, min(lim, int(counts)))

    def quantise_force(self, force_N: float) -> float:
        """[N] the force the drive applies for a command ``force_N``: limit, per-mille step."""
        return self.force_from_drive(self.force_to_drive(force_N))

    def quantise_position(self, position_m: float) -> float:
        """[m] the position the driver reports for a true ``position_m`` (relative counts)."""
        return self.position_from_drive(self.position_to_drive(position_m))

    def force_from_drive(self, per_mille: int) -> float:
        """0x6071 / 0x6077 [per mille] → [N]."""
        return self.polarity * per_mille * self.force_per_count

    def position_from_drive(self, counts: int) -> float:
        """0x6064 [counts] → [m] (relative; the caller subtracts the counts at enable)."""
        return self.polarity * counts * self.metres_per_count

    def position_to_drive(self, position_m: float) -> int:
        """[m] → 0x6064 [counts], truncated towards −∞ as an incremental encoder counts."""
        return int(math.floor(self.polarity * position_m / self.metres_per_count))

    def velocity_from_drive(self, counts_per_s: int) -> float:
        """0x606C [counts/s] → [m/s]."""
        return self.polarity * counts_per_s * self.metres_per_count

    def velocity_to_drive(self, velocity_m_s: float) -> int:
        """[m/s] → 0x606C [counts/s], rounded to nearest."""
        return int(round(self.polarity * velocity_m_s / self.metres_per_count))


@dataclass(frozen=True)
class BusConfig:
    """How to reach the drives: python-can interface and channel (driver parameters override)."""

    interface: str = 'virtual'      # python-can interface name: socketcan, pcan, kvaser, virtual
    channel: str = 'hfd_can0'       # interface channel: 'can0', 'PCAN_USBBUS1', any name (virtual)
    bitrate: int = 1000000          # [bit/s]
    eds_file: str = ''              # '' = built-in CiA 402 dictionary (hfd_control.cia402.od)
    sdo_timeout_s: float = 0.5      # [s] per SDO transfer during start-up
    tpdo_timeout_s: float = 0.05    # [s] wall time to wait for the TPDOs after a SYNC
    heartbeat_ms: int = 0           # drive producer heartbeat 0x1017 [ms], 0 = off
    master_node_id: int = 127       # node id of this master's heartbeat (COB-ID 0x700 + id)
    master_heartbeat_ms: int = 10   # [ms] period of the master's heartbeat; 0 = no watchdog
    consumer_heartbeat_ms: int = 25  # [ms] 0x1016: a drive reacts when none came for this long
    abort_connection_option: int = 3  # 0x6007: 0 none, 1 fault, 2 disable voltage, 3 quick stop

    def __post_init__(self):
        def whole(name, lo, hi):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi):
                raise UnitsConfigError(f'bus.{name} must be an integer {lo}..{hi}, got {v!r}')
        whole('master_node_id', 1, 127)
        whole('master_heartbeat_ms', 0, 65535)
        whole('consumer_heartbeat_ms', 0, 65535)
        whole('abort_connection_option', 0, 3)
        if self.master_heartbeat_ms and not \
                self.consumer_heartbeat_ms > self.master_heartbeat_ms:
            raise UnitsConfigError(
                f'bus.consumer_heartbeat_ms ({self.consumer_heartbeat_ms}) must be greater than '
                f'bus.master_heartbeat_ms ({self.master_heartbeat_ms}): a drive would stop '
                f'between two heartbeats of a live master')


@dataclass(frozen=True)
class SafetyConfig:
    """Limits of the safety supervisor (see :mod:`hfd_control.cia402.safety`)."""

    watchdog_cycles: int = 5            # cycles without a valid command → zero torque, latched
    following_error_m: float = 200e-6   # [m] |y_d − z2| above this → quick stop, latched
    reject_factor: float = 1.5          # |u| > reject_factor·force_limit → rejected, latched
    max_missed_tpdo: int = 3            # consecutive cycles without feedback → fault, latched

    def __post_init__(self):
        if not (isinstance(self.watchdog_cycles, int) and self.watchdog_cycles >= 1):
            raise UnitsConfigError(f'safety.watchdog_cycles must be an integer >= 1, '
                                   f'got {self.watchdog_cycles!r}')
        _finite_positive('safety.following_error_m', self.following_error_m)
        if not (math.isfinite(self.reject_factor) and self.reject_factor >= 1.0):
            raise UnitsConfigError(f'safety.reject_factor must be >= 1, got {self.reject_factor}')
        if not (isinstance(self.max_missed_tpdo, int) and self.max_missed_tpdo >= 1):
            raise UnitsConfigError(f'safety.max_missed_tpdo must be an integer >= 1, '
                                   f'got {self.max_missed_tpdo!r}')


@dataclass(frozen=True)
class CycleConfig:
    """The free-running cycle's fault policy and diagnostic thresholds
    (:mod:`hfd_control.cia402.cycle`; thresholds in per cent of the period, as
    controller_manager's ``diagnostics.threshold`` parameters)."""

    max_consecutive_late: int = 0       # late commands in a row -> CYCLE_TIMING fault; 0 = off
    max_consecutive_missed: int = 0     # missed periods in a row -> CYCLE_TIMING fault; 0 = off
    periodicity_mean_error_warn_pct: float = 5.0    # |mean interval - period| / period
    periodicity_mean_error_error_pct: float = 10.0
    periodicity_std_warn_pct: float = 10.0          # std dev of the interval / period
    periodicity_std_error_pct: float = 25.0
    execution_time_mean_warn_pct: float = 50.0      # mean execution time / period
    execution_time_mean_error_pct: float = 80.0
    #: read -> update -> write: the write (RPDOs + SYNC) goes out this fraction of the period
    #: after the cycle's deadline, not when the chain is done: the drives sample and switch
    #: the torque at the SYNC, so a SYNC that moved with the chain's execution time moved the
    #: sampling instant (v x jitter of false following error). 0 = at once after the chain.
    #: 0.5 leaves half the period for the chain and the rest (plus the read's 0.8 period
    #: wait) for the drives' answer: at 0.7 a 60 s soak lost it 3 times in a row (load 10).
    sync_phase: float = 0.5

    def __post_init__(self):
        if not (isinstance(self.sync_phase, float) and 0.0 <= self.sync_phase < 1.0):
            raise UnitsConfigError(f'cycle.sync_phase must be a float in [0, 1) (fraction of '
                                   f'the period), got {self.sync_phase!r}')
        for name in ('max_consecutive_late', 'max_consecutive_missed'):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 100000):
                raise UnitsConfigError(f'cycle.{name} must be an integer 0..100000 (0 = off), '
                                       f'got {v!r}')
        for what in ('periodicity_mean_error', 'periodicity_std', 'execution_time_mean'):
            warn = getattr(self, what + '_warn_pct')
            err = getattr(self, what + '_error_pct')
            _finite_positive(f'cycle.{what}_warn_pct', warn)
            _finite_positive(f'cycle.{what}_error_pct', err)
            if not warn <= err:
                raise UnitsConfigError(f'cycle.{what}_warn_pct ({warn}) must be <= '
                                       f'cycle.{what}_error_pct ({err})')


@dataclass(frozen=True)
class Cia402Config:
    """Everything in ``config/cia402.yaml``: bus, the two axes, safety limits."""

    screw_drive: AxisUnits
    linear_motor: AxisUnits
    bus: BusConfig = field(default_factory=BusConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    cycle: CycleConfig = field(default_factory=CycleConfig)

    def __post_init__(self):
        if self.screw_drive.node_id == self.linear_motor.node_id:
            raise UnitsConfigError(f'axes.screw_drive and axes.linear_motor need distinct node '
                                   f'ids, both are {self.screw_drive.node_id}')

    @property
    def axes(self):
        return (self.screw_drive, self.linear_motor)


def default_config_path() -> str:
    """``config/cia402.yaml`` of the source tree, else of the installed share directory."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidate = os.path.normpath(os.path.join(here, '..', '..', 'config', 'cia402.yaml'))
    if os.path.exists(candidate):
        return candidate
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory('hfd_control'), 'config', 'cia402.yaml')
    except Exception:  # noqa: BLE001 - ament index absent or package not installed
        return candidate


_AXIS_KEYS = {
    'rotary': {'node_id', 'kind', 'rated_torque_Nm', 'force_limit_N', 'polarity', 'lead_m',
               'counts_per_rev'},
    'linear': {'node_id', 'kind', 'rated_force_N', 'force_limit_N', 'polarity',
               'resolution_m'},
}


def _axis(name: str, raw: Mapping[str, Any]) -> AxisUnits:
    if not isinstance(raw, Mapping):
        raise UnitsConfigError(f'axes.{name} must be a mapping, got {raw!r}')
    kind = raw.get('kind')
    allowed = _AXIS_KEYS.get(kind)
    if allowed is None:
        raise UnitsConfigError(f"axes.{name}.kind must be 'rotary' or 'linear', got {kind!r}")
    unknown = set(raw) - allowed
    if unknown:
        raise UnitsConfigError(f'axes.{name}: unknown keys {sorted(unknown)}; '
                               f'allowed {sorted(allowed)}')
    rated_key = 'rated_torque_Nm' if kind == 'rotary' else 'rated_force_N'
    for key in ('node_id', rated_key, 'force_limit_N'):
        if key not in raw:
            raise UnitsConfigError(f'axes.{name}.{key} is missing')
    kw = dict(name=name, node_id=raw['node_id'], kind=kind, rated=float(raw[rated_key]),
              force_limit_N=float(raw['force_limit_N']), polarity=raw.get('polarity', 1))
    if kind == 'rotary':
        kw.update(lead_m=float(raw.get('lead_m', 0.0)), counts_per_rev=raw.get('counts_per_rev'))
    else:
        kw.update(resolution_m=float(raw.get('resolution_m', 0.0)))
    return AxisUnits(**kw)


def _section(cls, name: str, raw: Optional[Mapping[str, Any]]):
    raw = raw or {}
    if not isinstance(raw, Mapping):
        raise UnitsConfigError(f'{name} must be a mapping, got {raw!r}')
    allowed = set(cls.__dataclass_fields__)
    unknown = set(raw) - allowed
    if unknown:
        raise UnitsConfigError(f'{name}: unknown keys {sorted(unknown)}; '
                               f'allowed {sorted(allowed)}')
    return cls(**raw)


def config_from_dict(raw: Mapping[str, Any]) -> Cia402Config:
    """Build the config from the parsed YAML mapping (see ``config/cia402.yaml``)."""
    if not isinstance(raw, Mapping) or 'axes' not in raw:
        raise UnitsConfigError('the cia402 units file needs a top-level "axes" mapping')
    axes = raw['axes']
    for name in ('screw_drive', 'linear_motor'):
        if name not in axes:
            raise UnitsConfigError(f'axes.{name} is missing')
    return Cia402Config(screw_drive=_axis('screw_drive', axes['screw_drive']),
                        linear_motor=_axis('linear_motor', axes['linear_motor']),
                        bus=_section(BusConfig, 'bus', raw.get('bus')),
                        safety=_section(SafetyConfig, 'safety', raw.get('safety')),
                        cycle=_section(CycleConfig, 'cycle', raw.get('cycle')))


def load_config(path: Optional[str] = None) -> Cia402Config:
    """Read ``path`` (default :func:`default_config_path`) into a :class:`Cia402Config`."""
    path = path or default_config_path()
    try:
        with open(path, encoding='utf-8') as f:
            raw = yaml.safe_load(f)
    except OSError as exc:
        raise UnitsConfigError(f'cannot read the cia402 units file {path!r}: {exc}') from None
    return config_from_dict(raw)


def drive_raw_limits(raw_limit: Optional[Tuple[float, float]], config: Cia402Config,
                     source: str = 'the units file') -> Tuple[Tuple[float, float], str]:
    """The raw force limits [N] of a chain that feeds these drives: per axis the smaller of the
    scenario's (``raw_limit``; None = none) and the drive's ``force_limit_N`` (what the drive
    carries; its supervisor rejects above ``reject_factor`` times it and latches OUT_OF_RANGE).
    Returns the limits and one line saying where each came from (``source``: the units file's
    name), e.g. ``u2 raw limit 400 N from config/cia402.yaml, scenario asked 1000 N``."""
    limits, parts = [], []
    for i, axis in enumerate(config.axes):
        asked = None if raw_limit is None else float(raw_limit[i])
        drive = float(axis.force_limit_N)
        if asked is None or drive < asked:
            limits.append(drive)
            parts.append(f'u{i + 1} raw limit {drive:g} N from {source}, scenario asked '
                         + ('none' if asked is None else f'{asked:g} N'))
        else:
            limits.append(asked)
            parts.append(f'u{i + 1} raw limit {asked:g} N from the scenario ({source} allows '
                         f'{drive:g} N)')
    return (limits[0], limits[1]), '; '.join(parts)


def limit_to_drives(scenario, path: Optional[str] = None):
    """``(scenario with the raw limits of :func:`drive_raw_limits`, the line saying so)`` for
    the drives of units file ``path`` (default :func:`default_config_path`)."""
    path = path or default_config_path()
    limits, text = drive_raw_limits(scenario.saturation.raw_limit, load_config(path), path)
    return scenario.with_raw_limit(limits), text
