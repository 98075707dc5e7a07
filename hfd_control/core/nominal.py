"""Nominal controller C0 (thesis §3.4.2.1): rigid-body feedforward plus PID on the linear motor.

``u_ff0 = [m1 s² + b1 s; m2 s² + b2 s] y_d`` (eq. 3.37), evaluated from the analytic velocity and
acceleration of the trajectory, and ``u_fb0 = [0; K_p + K_i/s + K_d s/(T_f s + 1)] (y_d − z2)``
(eq. 3.38), discretised with the Tustin rule. Gains of Table 3.1 are tuned for 10 kHz: sampled at
1 kHz this loop is unstable (docs/design_basis.md §3).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np

from .errors import ConfigError
from .lti import DiscreteStateSpace
from .plant import PlantParams


@dataclass(frozen=True)
class PidGains:
    """Table 3.1 gains (MATLAB pidtune for a 10 Hz crossover)."""

    kp: float = 7.46e6      # [N/m]
    ki: float = 4.07e6      # [N/(m s)]
    kd: float = 1.01e5      # [N s/m]
    tf: float = 1.39e-4     # [s] derivative filter time constant

    def __post_init__(self):
        for name in ('kp', 'ki', 'kd', 'tf'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ConfigError(f'controller.{name} must be a finite number >= 0, got {v!r}')
        if self.kd > 0 and self.tf <= 0:
            raise ConfigError('controller.tf_s must be > 0 s when kd > 0')

    def transfer_function(self):
        """``(num, den)`` of ``K_p + K_i/s + K_d s/(T_f s + 1)`` over ``s (T_f s + 1)``."""
        kp, ki, kd, tf = self.kp, self.ki, self.kd, self.tf
        return (np.array([kp * tf + kd, kp + ki * tf, ki]), np.array([tf, 1.0, 0.0]))


class NominalController:
    """``step(y_d, v_d, a_d, z2) -> (u0_1, u0_2)`` [N] at one sample."""

    full_state = False         # output feedback on z2 only: the loop calls step
    null_motion = None         # no model of the motion the allocation adds

    def __init__(self, plant: PlantParams, gains: PidGains, dt: float):
        self.plant = plant
        self.gains = gains
        num, den = gains.transfer_function()
        self.pid = DiscreteStateSpace.from_tf(num, den, dt, method='tustin')
        self._m1, self._b1 = plant.m1, plant.b1
        self._m2, self._b2 = plant.m2, plant.b2

    def step(self, y_d: float, v_d: float, a_d: float, z2: float):
        u_fb = float(self.pid.step((y_d - z2,))[0])
        return (self._m1 * a_d + self._b1 * v_d,
                self._m2 * a_d + self._b2 * v_d + u_fb)

    def step_z(self, y_d: float, v_d: float, a_d: float, z) -> Tuple[float, float]:
        """:meth:`step` with the whole plant state ``z = (z1, z2, ż1, ż2)`` (it reads ``z2``)."""
        return self.step(y_d, v_d, a_d, z[1])

    def feedforward(self, reference: np.ndarray) -> np.ndarray:
        """The rigid-body feedforward (eq. 3.37) of a planned ``(y_d, v_d, a_d)`` sequence
        ``(n, 3)`` [m, m/s, m/s²]: ``(n, 2)`` [N] — the part of ``u0`` known before the move."""
        r = np.asarray(reference, dtype=float)
        return np.column_stack([self._m1 * r[:, 2] + self._b1 * r[:, 1],
                                self._m2 * r[:, 2] + self._b2 * r[:, 1]])

    def state_space(self):
        """This controller as a :class:`~hfd_control.core.nominal_loop.ControllerStateSpace`
        (no feedforward state: the rigid-body forces are a static map of ``r``)."""
        from .nominal_loop import pid_on_z2
        D_ff = np.array([[0.0, self._b1, self._m1], [0.0, self._b2, self._m2]])
        return pid_on_z2(self.pid, np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((2, 0)), D_ff)

    def nominal_loop(self, plant_model: DiscreteStateSpace):
        """This controller closed with ``plant_model``: the
        :class:`~hfd_control.core.nominal_loop.NominalLoop` of eq. (3.37)-(3.38) (the loop the
        model-based forecast and the causal limit use for Table 3.1)."""
        from .nominal_loop import NominalLoop
        return NominalLoop.build(plant_model, self)

    def reset(self) -> None:
        self.pid.reset()
