"""A known excitation added to the nominal controller's forces, for identification.

Scenario key ``excitation:`` (``config/scenarios/identify_excitation.yaml``): a pseudo-random
binary signal (PRBS) on each motor, ``r_i[k] = ± amplitude_i``, the sign drawn from a seeded
generator and held for ``clock_samples`` samples (a random binary sequence: flat spectrum up to
about ``rate / (2 clock_samples)``, first null at ``rate / clock_samples``), independent on the
two motors so that the 2×2 plant can be estimated frequency by frequency, between ``t_on_s`` and
``t_off_s``. ``u0 + r`` is what the nominal controller sends on; the saturation handler still
holds the raw limits.

The excitation is deterministic given the scenario (seed, rate), so the identification
(:mod:`.identification`) regenerates it from the run description a bag carries: it is the
instrument of the estimator, uncorrelated with the cut and measurement noise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from .errors import ConfigError


@dataclass(frozen=True)
class ExcitationConfig:
    amplitude: Tuple[float, float] = (150.0, 60.0)  # [N] PRBS level on u1 (screw), u2 (linear)
    clock_samples: int = 4            # [samples] a bit is held this long
    t_on: float = 0.5                 # [s] excitation starts
    t_off: float = 1e9                # [s] and stops (default: the end of the run)
    seed: int = 7                     # of the sign generator (independent of the cut's seed)

    def __post_init__(self):
        if not (len(self.amplitude) == 2 and all(
                math.isfinite(a) and a >= 0 for a in self.amplitude)):
            raise ConfigError('amplitude_N must be [screw_drive, linear_motor], two '
                              f'numbers >= 0 N, got {self.amplitude!r}')
        if not (isinstance(self.clock_samples, int) and self.clock_samples >= 1):
            raise ConfigError('clock_samples must be an integer >= 1, '
                              f'got {self.clock_samples!r}')
        if not (math.isfinite(self.t_on) and self.t_on >= 0 and self.t_off > self.t_on):
            raise ConfigError(f'need 0 <= t_on_s < t_off_s, got t_on_s {self.t_on!r}'
                              f', t_off_s {self.t_off!r}')
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ConfigError(f'seed must be an integer >= 0, got {self.seed!r}')


def excitation_sequence(cfg: ExcitationConfig, dt: float, n: int) -> np.ndarray:
    """The excitation ``r`` [N] of every sample, ``(n, 2)``."""
    rng = np.random.default_rng(cfg.seed)
    bits = -(-n // cfg.clock_samples)
    signs = np.where(rng.random((bits, 2)) < 0.5, -1.0, 1.0)
    r = np.repeat(signs, cfg.clock_samples, axis=0)[:n] * np.asarray(cfg.amplitude)
    t = np.arange(n) * dt
    r[(t < cfg.t_on) | (t >= cfg.t_off)] = 0.0
    return r


class ExcitedController:
    """The nominal controller with ``r[k]`` added to its ``u0[k]`` (one ``step`` per sample,
    in order; past the sequence's end nothing is added). Everything else is the wrapped
    controller's."""

    def __init__(self, inner, r: np.ndarray):
        self.inner = inner
        self.excitation = np.asarray(r, dtype=float)
        self._r = [tuple(row) for row in self.excitation.tolist()]
        self._k = 0

    def __getattr__(self, name):
        # only called for names not found normally; 'inner' itself missing (copy, pickle
        # build the object without __init__) must not recurse
        if name == 'inner' or (name.startswith('__') and name.endswith('__')):
            raise AttributeError(name)
        return getattr(self.inner, name)

    def _add(self, u):
        k = self._k
        self._k = k + 1
        if k >= len(self._r):
            return u
        r1, r2 = self._r[k]
        return u[0] + r1, u[1] + r2

    def step(self, y_d: float, v_d: float, a_d: float, z2: float):
        return self._add(self.inner.step(y_d, v_d, a_d, z2))

    def step_z(self, y_d: float, v_d: float, a_d: float, z):
        return self._add(self.inner.step_z(y_d, v_d, a_d, z))

    def reset(self) -> None:
        self.inner.reset()
        self._k = 0
