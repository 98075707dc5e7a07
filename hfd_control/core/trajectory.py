"""Rest-to-rest snap-limited trajectory (thesis Table 3.1, Fig. 3.4).

A step of height ``D`` passed through four moving-average windows of lengths
``T1 = D/v, T2 = v/a, T3 = a/j, T4 = j/s`` (decreasing) is a profile whose velocity,
acceleration, jerk and snap never exceed ``v, a, j, s``. With ``rect_i = H(t) − H(t − T_i)``,

.. math:: y_d(t) = \\frac{D}{T_1 T_2 T_3 T_4} \\sum_{S \\subseteq \\{1..4\\}} (-1)^{|S|}
          \\frac{(t - T_S)_+^4}{4!},

and the derivatives follow with powers 3, 2 (velocity, acceleration). The move lasts
``T1 + T2 + T3 + T4``.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from math import factorial

import numpy as np

from .errors import ConfigError


@dataclass(frozen=True)
class TrajectoryLimits:
    """Kinematic limits; the defaults are thesis Table 3.1 with the 50 mm stroke
    (docs/design_basis.md §3)."""

    stroke: float = 0.050       # [m] (Table 3.1 prints 5 mm, which cannot cruise 1 s-4.5 s)
    velocity: float = 0.010     # [m/s]
    acceleration: float = 0.020  # [m/s²]
    jerk: float = 0.200         # [m/s³]
    snap: float = 10.0          # [m/s⁴]
    start: float = 0.0          # [s] start time of the move

    def __post_init__(self):
        for name in ('stroke', 'velocity', 'acceleration', 'jerk', 'snap'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f'trajectory.{name} must be > 0, got {value!r}')
        if not (np.isfinite(self.start) and self.start >= 0):
            raise ConfigError(f'trajectory.start_s must be >= 0 s, got {self.start!r}')
        w = self.windows
        if not all(w[i] >= w[i + 1] for i in range(3)):
            raise ConfigError(
                'trajectory limits must give decreasing window lengths D/v >= v/a >= a/j >= j/s '
                f'(got {", ".join(f"{x:.4g} s" for x in w)}); lower the velocity or raise the '
                'stroke/acceleration')

    @property
    def windows(self):
        """Window lengths ``(D/v, v/a, a/j, j/s)`` [s]."""
        return (self.stroke / self.velocity, self.velocity / self.acceleration,
                self.acceleration / self.jerk, self.jerk / self.snap)

    @property
    def duration(self) -> float:
        """Time from start to rest [s]."""
        return float(sum(self.windows))


def profile(limits: TrajectoryLimits, t: np.ndarray):
    """Position [m], velocity [m/s], acceleration [m/s²] at times ``t`` [s] (vectorised)."""
    t = np.asarray(t, dtype=float) - limits.start
    T = limits.windows
    gain = limits.stroke / np.prod(T)
    pos = np.zeros_like(t)
    vel = np.zeros_like(t)
    acc = np.zeros_like(t)
    for r in range(5):
        for subset in combinations(range(4), r):
            tau = np.maximum(t - sum(T[i] for i in subset), 0.0)
            sign = (-1.0) ** r
            pos += sign * tau ** 4 / factorial(4)
            vel += sign * tau ** 3 / factorial(3)
            acc += sign * tau ** 2 / factorial(2)
    pos, vel, acc = gain * pos, gain * vel, gain * acc
    done = t >= limits.duration
    pos[done], vel[done], acc[done] = limits.stroke, 0.0, 0.0
    return pos, vel, acc


class TrajectoryGenerator:
    """Sampled reference: ``sample(k)`` gives ``(y_d, v_d, a_d)`` at ``t = k dt``.

    The table is computed once (vectorised); after the end of the table the move is at rest.
    """

    def __init__(self, limits: TrajectoryLimits, dt: float, n_steps: int):
        self.limits = limits
        self.dt = float(dt)
        t = np.arange(n_steps) * self.dt
        self.position, self.velocity, self.acceleration = profile(limits, t)
        self._rows = list(zip(self.position.tolist(), self.velocity.tolist(),
                              self.acceleration.tolist()))
        self._rest = (float(limits.stroke), 0.0, 0.0)

    def plan(self) -> np.ndarray:
        """The whole planned move ``(y_d, v_d, a_d)`` of every sample, ``(n, 3)`` [m, m/s,
        m/s²] (what the trajectory node publishes on /hfd/plan)."""
        return np.column_stack([self.position, self.velocity, self.acceleration])

    def sample(self, k: int):
        rows = self._rows
        return rows[k] if 0 <= k < len(rows) else self._rest
