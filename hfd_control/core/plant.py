"""Two-mass model of the hybrid feed drive.

Thesis §2.3.2, eq. (2.9)-(2.11); §3.4.1, eq. (3.28)-(3.30).

States ``x = [z1, z2, ż1, ż2]`` [m, m, m/s, m/s]; inputs ``[u1, u2, d]`` [N]: the screw-drive
force on the rotating mass ``m1``, the linear-motor force and the cutting disturbance on the table
``m2``. The controlled output is ``y = z2``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .lti import DiscreteStateSpace


def _positive(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not (np.isfinite(value) and value > 0):
            raise ConfigError(f'{owner}.{name} must be a finite number > 0, got {value!r}')


@dataclass(frozen=True)
class PlantParams:
    """Identified two-mass parameters (thesis Table 2.1)."""

    m1: float = 616.2      # [kg] equivalent rotating mass (screw, nut, motor)
    m2: float = 46.3       # [kg] table mass
    b1: float = 44.8       # [kg/s] viscous damping at m1
    b2: float = 83.3       # [kg/s] viscous damping at m2
    c: float = 5777.2      # [kg/s] damping of the connection
    k: float = 3.1469e6    # [N/m] stiffness of the connection (3.1469 N/µm)

    def __post_init__(self):
        _positive('plant', m1=self.m1, m2=self.m2, b1=self.b1, b2=self.b2, c=self.c, k=self.k)

    # -- polynomials (highest power first) ---------------------------------------------------
    @property
    def g1n(self) -> np.ndarray:
        """Numerator of G1 = z2/u1: ``c s + k`` (eq. 3.30)."""
        return np.array([self.c, self.k])

    @property
    def g2n(self) -> np.ndarray:
        """Numerator of G2 = z2/u2: ``m1 s² + (c + b1) s + k`` (eq. 3.30)."""
        return np.array([self.m1, self.c + self.b1, self.k])

    @property
    def d_ol(self) -> np.ndarray:
        """Open-loop denominator ``D_ol`` of eq. (2.11) (it has a root at s = 0)."""
        m1, m2, b1, b2, c, k = self.m1, self.m2, self.b1, self.b2, self.c, self.k
        return np.array([m1 * m2, b1 * m2 + b2 * m1 + c * (m1 + m2),
                         c * (b1 + b2) + k * (m1 + m2) + b1 * b2, (b1 + b2) * k, 0.0])

    def state_space(self):
        """Continuous physical matrices ``(A, B, C, D)`` of eq. (3.28); outputs = all states."""
        m1, m2, b1, b2, c, k = self.m1, self.m2, self.b1, self.b2, self.c, self.k
        A = np.array([[0, 0, 1, 0],
                      [0, 0, 0, 1],
                      [-k / m1, k / m1, -(b1 + c) / m1, c / m1],
                      [k / m2, -k / m2, c / m2, -(b2 + c) / m2]])
        B = np.array([[0, 0, 0],
                      [0, 0, 0],
                      [1 / m1, 0, 0],
                      [0, 1 / m2, 1 / m2]])
        return A, B, np.eye(4), np.zeros((4, 3))

    def mode_hz(self) -> float:
        """Undamped natural frequency of the two-mass mode [Hz] (from the roots of D_ol)."""
        roots = np.roots(self.d_ol)
        osc = roots[np.abs(roots.imag) > 1e-9]
        return float(np.abs(osc[0]) / (2 * np.pi))


@dataclass(frozen=True)
class MotorParams:
    """Motor constants (thesis §2.3.2); the Joule-heat weight is ``R = diag(Km1⁻², Km2⁻²)``."""

    Km1: float = 380.8     # [N/√W] screw drive, converted with 2π/lead
    Km2: float = 21.0      # [N/√W] linear motor

    def __post_init__(self):
        _positive('motors', Km1=self.Km1, Km2=self.Km2)

    @property
    def R(self) -> np.ndarray:
        """Energy weight of eq. (2.13) [W/N²]."""
        return np.diag([self.Km1 ** -2, self.Km2 ** -2])

    @property
    def gamma(self) -> float:
        """Efficiency ratio ``(Km1/Km2)²`` (328.8 for this machine)."""
        return (self.Km1 / self.Km2) ** 2


class TwoMassPlant:
    """The plant simulator's core: eq. (3.28) discretised exactly (ZOH) at ``dt`` [s].

    ``output()`` returns ``(z1, z2, ż1, ż2)`` at sample k; ``update(u1, u2, d)`` integrates with
    the inputs held over ``[k dt, (k+1) dt)``.
    """

    def __init__(self, params: PlantParams, dt: float):
        self.params = params
        self.dt = float(dt)
        A, B, C, D = params.state_space()
        self.model = DiscreteStateSpace.from_continuous(A, B, C, D, dt, method='zoh')
        self._M = np.hstack([self.model.A, self.model.B])   # x[k+1] = [A B] [x; u]
        self._xu = np.zeros(7)
        self.x = np.zeros(4)

    def output(self):
        x = self.x
        return float(x[0]), float(x[1]), float(x[2]), float(x[3])

    def update(self, u1: float, u2: float, d: float) -> None:
        xu = self._xu
        xu[:4] = self.x
        xu[4:] = (u1, u2, d)
        self.x = self._M @ xu

    def reset(self) -> None:
        self.x = np.zeros(4)

    def discrete_numerators(self):
        """Numerators ``N1(z), N2(z)`` and denominator ``D(z)`` of the ZOH ``z2/u1, z2/u2``.

        Both share ``D(z) = det(zI − A_d)``, so ``[−N2; N1]`` spans the exact null space of the
        sampled plant. The numerators come from the Markov parameters (``N = D · H`` truncated),
        which keeps the tiny sampling-zero coefficients accurate; ``scipy.signal.ss2tf`` loses
        them to cancellation (it returned N1(1)/N2(1) = 1.06 instead of 1 here).
        """
        A, B = self.model.A, self.model.B
        den = np.poly(A).real
        n = A.shape[0]
        nums = []
        for col in (0, 1):
            h = np.zeros(n + 1)            # h[0] = D = 0, h[j] = C A^(j-1) B
            Ab = B[:, col].copy()
            for j in range(1, n + 1):
                h[j] = Ab[1]
                Ab = A @ Ab
            # coefficient of z^(n-j) in N: sum_i den[i] h[j-i]
            nums.append(np.array([sum(den[i] * h[j - i] for i in range(j + 1))
                                  for j in range(n + 1)]))
        return nums[0], nums[1], den
