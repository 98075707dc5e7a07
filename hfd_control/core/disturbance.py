"""Cutting-force disturbance on the table (thesis eq. (3.35)-(3.36)).

``d = dc + Σ a_i cos(2π f_i t + φ_i) + H_d n`` inside the window ``[t_on, t_off]`` and 0 outside,
with ``H_d = ω_d/(s + ω_d)`` (ZOH) driven by zero-mean white noise ``n`` of standard deviation σ,
drawn once per sample at the simulation rate from ``numpy.random.default_rng(seed)``. The noise
power after ``H_d`` grows with the rate (σ² dt ω_d/2 for ω_d dt ≪ 1), so results name both.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Tuple

import numpy as np
from scipy import signal

from .errors import ConfigError


@dataclass(frozen=True)
class Harmonic:
    amplitude: float        # [N]
    frequency: float        # [Hz]
    phase: float = 0.0      # [rad]


@dataclass(frozen=True)
class DisturbanceConfig:
    """Defaults: eq. (3.35), 100 cos(20πt) − 100 + H_d N(0, 100²) during 1 s ≤ t ≤ 4.5 s."""

    dc: float = -100.0                                   # [N]
    harmonics: Tuple[Harmonic, ...] = field(default=(Harmonic(100.0, 10.0),))
    noise_sigma: float = 100.0                           # [N] σ of n per sample
    noise_cutoff: float = 30.0                           # [Hz] ω_d/2π of H_d
    t_on: float = 1.0                                    # [s]
    t_off: float = 4.5                                   # [s]

    def __post_init__(self):
        if not (self.noise_sigma >= 0 and np.isfinite(self.noise_sigma)):
            raise ConfigError('disturbance.noise_sigma_N must be >= 0 N, '
                              f'got {self.noise_sigma!r}')
        if not (self.noise_cutoff > 0 and np.isfinite(self.noise_cutoff)):
            raise ConfigError('disturbance.noise_cutoff_hz must be > 0 Hz, '
                              f'got {self.noise_cutoff!r}')
        if not (0 <= self.t_on <= self.t_off):
            raise ConfigError('disturbance window must satisfy 0 <= t_on_s <= t_off_s, '
                              f'got t_on_s={self.t_on!r}, t_off_s={self.t_off!r}')
        for i, h in enumerate(self.harmonics):
            if not (np.isfinite(h.amplitude) and h.frequency >= 0 and np.isfinite(h.frequency)):
                raise ConfigError(f'disturbance.harmonics[{i}] needs a finite amplitude_N and '
                                  f'frequency_hz >= 0, got {h!r}')


def disturbance_sequence(cfg: DisturbanceConfig, dt: float, n_steps: int, seed: int) -> np.ndarray:
    """The disturbance ``d[k]`` [N] for ``k = 0 .. n_steps-1``."""
    t = np.arange(n_steps) * dt
    d = np.full(n_steps, cfg.dc)
    for h in cfg.harmonics:
        d += h.amplitude * np.cos(2 * np.pi * h.frequency * t + h.phase)
    if cfg.noise_sigma > 0:
        rng = np.random.default_rng(seed)
        n = rng.normal(0.0, cfg.noise_sigma, n_steps)
        wd = 2 * np.pi * cfg.noise_cutoff
        num, den, _ = signal.cont2discrete(([wd], [1.0, wd]), dt, method='zoh')
        d += signal.lfilter(np.ravel(num), den, n)
    window = (t >= cfg.t_on - 1e-12) & (t <= cfg.t_off + 1e-12)
    d[~window] = 0.0
    return d
