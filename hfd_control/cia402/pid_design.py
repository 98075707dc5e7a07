"""Nominal PID presets for CANopen cycle rates (1 kHz, 2 kHz): loop analysis with python-control.

The Table 3.1 PID (K_p 7.46e6 N/m, K_i 4.07e6 N/(m s), K_d 1.01e5 N s/m, T_f 1.39e-4 s) acts on
``u2`` only and crosses over three times: at 10 Hz, back up at 13 Hz (the anti-resonance of G2
at √(k/m1) = 11.4 Hz) and at ≈ 340 Hz, where ``|L| ≈ K_d/(m2 ω)`` on the table-mass line. That last
crossover needs a fast sample: at 1 kHz the closed loop is unstable (docs/design_basis.md §3).

Presets keep the PID structure and place the high crossover where the sampling allows. With
``ω_c = 2π f_c``: ``K_d = m2 ω_c`` (``|L| ≈ 1`` at ω_c on the ``1/(m2 s²)`` asymptote above the
43 Hz mode; the actual crossover lands somewhat higher), ``K_p = r K_d ω_c`` (PID zero below
``f_c`` for phase lead), ``K_i = K_p · 1 s⁻¹``, ``T_f = 1/(6 ω_c)``:

* 1 kHz: ``f_c`` = 60 Hz, r = 0.5;  2 kHz: ``f_c`` = 150 Hz, r = 0.15.

They were picked from a grid (f_c in 10 Hz steps, r, K_i/K_p, T_f) by the smallest RMS tracking
error of the reference scenario (no allocator, offline core), among designs with phase margin
≥ 45° and upper gain margin ≥ 6 dB, that keep ≥ 30° and ≥ 3 dB with one extra sample of delay
(a real CiA 402 drive applies a synchronous target at the next SYNC). Analysis: G2 = z2/u2 from
the physical state space (docs/design_basis.md §1, eq. 3.28) discretised with ZOH, the PID with
Tustin (as the core does), ``L = C G2`` as a state space evaluated on a dense frequency grid (a
transfer-function product loses precision, docs/design_basis.md §7).

``python -m hfd_control.cia402.pid_design`` prints the margins of the presets and of Table 3.1.
"""
from __future__ import annotations

from typing import Dict, List, NamedTuple, Tuple

import control as ct
import numpy as np

from hfd_control.core.plant import PlantParams

#: (K_p [N/m], K_i [N/(m s)], K_d [N s/m], T_f [s]) per rate [Hz]; Table 3.1 at 10 kHz.
PRESETS: Dict[float, Tuple[float, float, float, float]] = {
    1000.0: (3.30e6, 3.30e6, 1.75e4, 4.4e-4),
    2000.0: (6.20e6, 6.20e6, 4.36e4, 1.77e-4),
    10000.0: (7.46e6, 4.07e6, 1.01e5, 1.39e-4),
}


class LoopMargins(NamedTuple):
    """Margins of the sampled loop ``L = C_d G2_zoh`` (``extra_delay`` samples added)."""

    stable: bool                               # closed-loop poles inside the unit circle
    crossovers: List[Tuple[float, float]]      # (f [Hz], phase margin [deg] in (-180, 180])
    gain_margins: List[Tuple[float, float]]    # (f [Hz], gain margin [dB]) at each -180° crossing
    stability_margin: float                    # min |1 + L| (1 / peak sensitivity)

    @property
    def high_crossover(self) -> Tuple[float, float]:
        """The last crossover (the bandwidth-setting one)."""
        return self.crossovers[-1]

    @property
    def upper_gain_margin_dB(self) -> float:
        """Smallest gain margin above 5 Hz (below, the loop is conditionally stable: the
        double integrator plus the PID integrator keep the phase below -180°)."""
        upper = [gm for f, gm in self.gain_margins if f > 5.0]
        return min(upper) if upper else float('inf')


def loop(gains, rate_hz: float, extra_delay: int = 0, plant: PlantParams = PlantParams()):
    """``L(z) = C_d(z) G2(z) z^-extra_delay`` as a discrete python-control state space."""
    T = 1.0 / rate_hz
    A, B, C, _ = plant.state_space()
    g2 = ct.c2d(ct.ss(A, B[:, 1:2], C[1:2, :], 0), T, 'zoh')
    kp, ki, kd, tf = gains
    pid = ct.c2d(ct.tf([kp * tf + kd, kp + ki * tf, ki], [tf, 1.0, 0.0]), T, 'tustin')
    L = ct.series(ct.ss(pid), g2)
    if extra_delay:
        L = ct.series(L, ct.ss(ct.tf([1.0], [1.0] + [0.0] * extra_delay, T)))
    return L


def margins(gains, rate_hz: float, extra_delay: int = 0, n_points: int = 6000) -> LoopMargins:
    """Crossovers, phase and gain margins and closed-loop stability of :func:`loop`."""
    L = loop(gains, rate_hz, extra_delay)
    w = np.logspace(-1, np.log10(np.pi * rate_hz * 0.9999), n_points)
    resp = ct.frequency_response(L, w)
    h = np.asarray(resp.complex).ravel()
    mag, ang = np.abs(h), np.degrees(np.angle(h))
    f = w / (2 * np.pi)
    cross = np.nonzero(np.diff(np.sign(mag - 1.0)))[0]
    pms = [(float(f[i]), float((ang[i] + 360.0) % 360.0 - 180.0)) for i in cross]
    wraps = np.nonzero(np.abs(np.diff(ang)) > 180.0)[0]           # phase passes ±180°
    gms = [(float(f[i]), float(-20 * np.log10(mag[i]))) for i in wraps]
    stable = bool(np.all(np.abs(ct.poles(ct.feedback(L, 1))) < 1.0))
    return LoopMargins(stable, pms, gms, float(np.min(np.abs(1.0 + h))))


def report() -> str:
    lines = []
    for rate, gains in sorted(PRESETS.items()):
        for label, r in ((f'{rate:g} Hz preset', rate),) + (
                (('Table 3.1 at 1 kHz', 1000.0), ('Table 3.1 at 2 kHz', 2000.0))
                if rate == 10000.0 else ()):
            for delay in (0, 1):
                m = margins(gains, r, delay)
                fc, pm = m.high_crossover
                lines.append(f'{label:20s} delay +{delay}: stable={m.stable!s:5s} '
                             f'crossovers ' + ', '.join(f'{x:.1f} Hz' for x, _ in m.crossovers)
                             + f'; PM at {fc:.0f} Hz = {pm:.1f} deg; upper GM = '
                             f'{m.upper_gain_margin_dB:.1f} dB; min|1+L| = '
                             f'{m.stability_margin:.2f}')
    return '\n'.join(lines)


if __name__ == '__main__':
    print(report())
