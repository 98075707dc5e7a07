"""The machine the simulator runs, where it differs from the model every design uses.

A scenario's ``plant:`` is the two-mass *model* (thesis §2.3.2, Table 2.1); its ``machine:``
(optional) is the plant the simulator integrates: the offline loop, ``plant_sim`` and the
simulated CiA 402 drives. Without ``machine:`` the simulated plant is the model itself
(:class:`~.plant.TwoMassPlant`, bit for bit). A machine adds what the two-mass model leaves out
(thesis Fig. 2.3: further resonances at ~400, 487 and 847 Hz; Coulomb friction on the rotary
side; docs/design_basis.md §7):

* **modes** — each a further body of mass ``m_r`` tied to the table ``m2`` (``body: table``,
  the default) or to the rotating mass ``m1`` (``body: rotary``: a screw-side mode, which the
  rotary force balance and so the null space sees) by a spring ``k_r = m_r ω_r²`` and a damper
  ``c_r = 2 ζ_r m_r ω_r`` (``ω_r = 2π frequency_hz``). ``frequency_hz`` is the body's natural
  frequency against its host held still: the *anti-resonance* of the host's FRF; the resonance
  peak lies ``√(1 + m_r/m_host)`` higher (``m_host`` = m2 or m1; 1.049x for the default 10 %
  body on the table). Below the mode the body moves with its host: it adds ``m_r`` to the
  low-frequency table (rotary) mass, which an identification then sees as ``m2 + m_r``
  (``m1 + m_r``). The peak must lie below the Nyquist frequency (``rate_hz / 2``,
  :func:`~.input_checks.check_sampling`): above it the sampled positions show the mode at an
  alias frequency, which no sampled machine would present to its controller;
* **current loop** — each motor's force lags its command, ``τ Ḟ_i = u_i − F_i``,
  ``τ = 1/(2π current_loop_hz)`` (first order);
* **Coulomb friction** ``F_c`` on the rotating mass ``m1``, simulated *implicitly* at the plant
  rate (time stepping with set-valued friction, as in Stewart–Trinkle/Moreau schemes): over each
  sample the friction force is held and chosen as the one in ``[−F_c, F_c]`` that brings ``ż1``
  at the end of the sample to zero if such a force exists (stick), else ``∓F_c`` opposing the
  velocity the sample would end with without friction (slip). It neither chatters around
  ``ż1 = 0`` nor needs a smoothing constant, and a body held by less than ``F_c`` stays at rest.

The linear part is built as physical state-space matrices (states ``z1, z2, ż1, ż2``, then
``z_r, ż_r`` per mode, then ``F1, F2`` with a current loop) and sampled exactly (ZOH); no
transfer-function products (docs/design_basis.md §1, §7).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from .errors import ConfigError
from .lti import DiscreteStateSpace
from .plant import PlantParams, TwoMassPlant

#: a mode's body mass when none is given: this share of its host's mass (m2 on the table)
DEFAULT_MODE_MASS_SHARE = 0.10
#: where a mode's body hangs: the table m2 or the rotating mass m1
MODE_BODIES = ('table', 'rotary')


@dataclass(frozen=True)
class Mode:
    """A further body on the table (see the module docstring)."""

    frequency_hz: float                 # [Hz] natural frequency against a still table
    damping_ratio: float                # [-] of the body's spring-damper
    mass_kg: Optional[float] = None     # [kg]; None: DEFAULT_MODE_MASS_SHARE of its host
    body: str = 'table'                 # the host: 'table' (m2) or 'rotary' (m1)

    def __repr__(self) -> str:
        # body shown only when not the default: the scenario_repr of older bags still matches
        return (f'Mode(frequency_hz={self.frequency_hz!r}, damping_ratio={self.damping_ratio!r}'
                f', mass_kg={self.mass_kg!r}'
                + (f', body={self.body!r})' if self.body != 'table' else ')'))

    def __post_init__(self):
        if self.body not in MODE_BODIES:
            raise ConfigError(f'body must be one of {", ".join(MODE_BODIES)}, '
                              f'got {self.body!r}')
        if not (math.isfinite(self.frequency_hz) and 0 < self.frequency_hz):
            raise ConfigError(f'frequency_hz must be > 0 Hz, '
                              f'got {self.frequency_hz!r}')
        if not (math.isfinite(self.damping_ratio) and 0 <= self.damping_ratio < 1):
            raise ConfigError(f'damping_ratio must be in [0, 1), '
                              f'got {self.damping_ratio!r}')
        if self.mass_kg is not None and not (math.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise ConfigError(f'mass_kg must be > 0 kg or absent, '
                              f'got {self.mass_kg!r}')


@dataclass(frozen=True)
class MachineParams:
    """The simulated machine: two-mass parameters (the model's where ``machine:`` gives none)
    plus the dynamics the model leaves out."""

    plant: PlantParams = dataclasses.field(default_factory=PlantParams)
    modes: Tuple[Mode, ...] = ()
    coulomb: float = 0.0                        # [N] Coulomb friction on m1 (rotary side)
    current_loop_hz: Optional[float] = None     # [Hz] first-order force lag; None: none

    def __post_init__(self):
        if not (math.isfinite(self.coulomb) and self.coulomb >= 0):
            raise ConfigError(f'machine.coulomb_N must be >= 0 N, got {self.coulomb!r}')
        if self.current_loop_hz is not None and not (math.isfinite(self.current_loop_hz)
                                                     and self.current_loop_hz > 0):
            raise ConfigError('machine.current_loop_hz must be > 0 Hz or null, '
                              f'got {self.current_loop_hz!r}')

    @property
    def is_two_mass(self) -> bool:
        """Nothing beyond the two-mass model (only its parameters may differ)."""
        return not self.modes and self.coulomb == 0.0 and self.current_loop_hz is None

    def mode_masses(self) -> Tuple[float, ...]:
        return tuple(DEFAULT_MODE_MASS_SHARE * self.host_mass(m) if m.mass_kg is None
                     else m.mass_kg for m in self.modes)

    def host_mass(self, mode: Mode) -> float:
        return self.plant.m1 if mode.body == 'rotary' else self.plant.m2

    def mode_peaks_hz(self) -> Tuple[float, ...]:
        """Each mode's resonance peak ``frequency_hz √(1 + m_r/m_host)`` [Hz]."""
        return tuple(m.frequency_hz * math.sqrt(1.0 + mr / self.host_mass(m))
                     for m, mr in zip(self.modes, self.mode_masses()))

    def state_space(self):
        """Continuous physical matrices ``(A, B)``; inputs ``[u1, u2, d, f]``: the force
        commands [N], the cut force on the table [N] and the friction force on ``m1`` [N]."""
        p = self.plant
        masses = self.mode_masses()
        n_modes = len(self.modes)
        lag = self.current_loop_hz is not None
        n = 4 + 2 * n_modes + (2 if lag else 0)
        # mass, damping and stiffness matrices of the bodies q = [z1, z2, z_r...]
        nb = 2 + n_modes
        M = np.diag([p.m1, p.m2, *masses])
        Cm = np.zeros((nb, nb))
        K = np.zeros((nb, nb))
        Cm[0, 0], Cm[1, 1] = p.b1, p.b2

        def couple(mat, i, j, value):
            mat[i, i] += value
            mat[j, j] += value
            mat[i, j] -= value
            mat[j, i] -= value

        couple(Cm, 0, 1, p.c)
        couple(K, 0, 1, p.k)
        for r, (mode, m_r) in enumerate(zip(self.modes, masses)):
            w = 2 * np.pi * mode.frequency_hz
            host = 0 if mode.body == 'rotary' else 1
            couple(K, host, 2 + r, m_r * w * w)
            couple(Cm, host, 2 + r, 2 * mode.damping_ratio * m_r * w)
        Mi = np.diag(1.0 / np.diag(M))
        # states [q positions..., q velocities...] then reorder to z1, z2, ż1, ż2, z_r, ż_r ...
        A2 = np.zeros((2 * nb, 2 * nb))
        A2[:nb, nb:] = np.eye(nb)
        A2[nb:, :nb] = -Mi @ K
        A2[nb:, nb:] = -Mi @ Cm
        force = np.zeros((2 * nb, 4))          # force inputs [F1, F2, d, f] on the bodies
        force[nb, 0] = force[nb, 3] = 1.0 / p.m1
        force[nb + 1, 1] = force[nb + 1, 2] = 1.0 / p.m2
        order = [0, 1, nb, nb + 1]
        for r in range(n_modes):
            order += [2 + r, nb + 2 + r]
        A = np.zeros((n, n))
        B = np.zeros((n, 4))
        m = 2 * nb
        A[:m, :m] = A2[np.ix_(order, order)]
        B[:m] = force[order]
        if lag:
            tau = 1.0 / (2 * np.pi * self.current_loop_hz)
            # F1, F2 (states m, m+1) act where u1, u2 would: move those columns onto the states
            A[:m, m] = B[:m, 0]
            A[:m, m + 1] = B[:m, 1]
            B[:m, 0] = B[:m, 1] = 0.0
            A[m, m] = A[m + 1, m + 1] = -1.0 / tau
            B[m, 0] = B[m + 1, 1] = 1.0 / tau
        return A, B


class MachinePlant(TwoMassPlant):
    """The simulated machine (ZOH at ``dt``), with the :class:`TwoMassPlant` interface:
    ``output()`` is ``(z1, z2, ż1, ż2)`` of sample k, ``update(u1, u2, d)`` integrates to k+1.

    ``model`` is the linear part with inputs ``[u1, u2, d]`` (what the energy floor and the
    causal limit of a run use: :meth:`discrete_numerators` holds for any order);
    ``params`` the machine's two-mass parameters.
    """

    def __init__(self, machine: MachineParams, dt: float):
        self.machine = machine
        self.params = machine.plant
        self.dt = float(dt)
        A, B = machine.state_space()
        n = A.shape[0]
        full = DiscreteStateSpace.from_continuous(A, B, np.eye(n), np.zeros((n, 4)), dt)
        self.model = DiscreteStateSpace(full.A, full.B[:, :3], np.eye(n), np.zeros((n, 3)), dt)
        self._M = np.hstack([full.A, full.B[:, :3]])
        self._bf = full.B[:, 3].copy()               # the friction force's column
        self._bf_v = float(self._bf[2])              # its effect on ż1 at the sample's end
        self._fc = float(machine.coulomb)
        self._n = n
        self._xu = np.zeros(n + 3)
        self.x = np.zeros(n)
        self.friction = 0.0                          # [N] the friction force of the last sample

    def output(self):
        x = self.x
        return float(x[0]), float(x[1]), float(x[2]), float(x[3])

    def update(self, u1: float, u2: float, d: float) -> None:
        xu = self._xu
        xu[:self._n] = self.x
        xu[self._n:] = (u1, u2, d)
        x = self._M @ xu
        if self._fc > 0.0:
            v_free = x[2]
            f = -v_free / self._bf_v                 # the force that ends the sample at rest
            if abs(f) > self._fc:                    # slip: full friction against the motion
                f = -self._fc if v_free > 0 else self._fc
            x += self._bf * f
            self.friction = f
        self.x = x

    def reset(self) -> None:
        self.x = np.zeros(self._n)
        self.friction = 0.0


def simulated_plant(plant: PlantParams, machine: Optional[MachineParams], dt: float
                    ) -> TwoMassPlant:
    """The plant the simulator runs: the model (``machine`` None), the two-mass plant of the
    machine's parameters, or a :class:`MachinePlant` with its further dynamics."""
    if machine is None:
        return TwoMassPlant(plant, dt)
    if machine.is_two_mass:
        return TwoMassPlant(machine.plant, dt)
    return MachinePlant(machine, dt)


def machine_of(sc) -> MachineParams:
    """The machine of scenario ``sc`` (the model as a machine when it has no ``machine:``)."""
    m = getattr(sc, 'machine', None)
    return MachineParams(plant=sc.plant) if m is None else m


def scenario_machine_plant(sc) -> TwoMassPlant:
    """:func:`simulated_plant` of scenario ``sc`` at its rate."""
    return simulated_plant(sc.plant, getattr(sc, 'machine', None), sc.dt)
