"""Nominal PID presets for CANopen cycle rates (1 kHz, 2 kHz): loop analysis with python-control.

The Table 3.1 PID (K_p 7.46e6 N/m, K_i 4.07e6 N/(m s), K_d 1.01e5 N s/m, T_f 1.39e-4 s) acts on
``u2`` only and crosses over three times: at 10 Hz, back up at 13 Hz (the anti-resonance of G2
at √(k/m1) = 11.4 Hz) and at ≈ 340 Hz, where ``|L| ≈ K_d/(m2 ω)`` on the table-mass line. That last
crossover needs a fast sample: at 1 kHz the closed loop is unstable (docs/design_basis.md §3).

Presets keep the PID structure and place the high crossover where the sampling allows. With
``ω_c = 2π f_c``: ``K_d = m2 ω_c`` (``|L| ≈ 1`` at ω_c on the ``1/(m2 s²)`` asymptote above the
43 Hz mode; the actual crossover lands somewhat higher), ``K_p = r K_d ω_c`` (PID zero below
``f_c`` for phase lead), ``K_i = K_p · 1 s⁻¹``, ``T_f = 1/(6 ω_c)`` (:func:`rule_gains`).

**Selection rule** (:func:`select_preset`): designed on the loop the drives make. A CiA 402
drive in cyclic synchronous torque mode applies the target torque of SYNC n's cycle at SYNC
n + 1: one sample of computation delay. Among the grid (f_c in 10 Hz steps up to rate / 10,
r in :data:`RATIOS`) the designs that keep, *with that delay*, phase margin ≥ 45° and upper
gain margin ≥ 6 dB, and ≥ 30° with one sample more (a late command), the one with the smallest
RMS tracking error of the reference scenario with the drive's delay (:func:`tracking_cost`):

* 1 kHz: ``f_c`` = 40 Hz, r = 0.5;  2 kHz: ``f_c`` = 70 Hz, r = 0.5.

(Before issue 17 the presets were selected on the loop without delay and only checked with it:
1 kHz 60 Hz / r 0.5, 31.3° with the drive's delay and 1.0° with a late command on top; 2 kHz
150 Hz / r 0.15, 35.5° and 6.2°; the free-running loop through the drives latched OUT_OF_RANGE.)
Analysis: G2 = z2/u2 from the physical state space (docs/design_basis.md §1, eq. 3.28)
discretised with ZOH, the PID with Tustin (as the core does), ``L = C G2`` as a state space
evaluated on a dense frequency grid (a transfer-function product loses precision,
docs/design_basis.md §7).

``python -m hfd_control.cia402.pid_design`` prints the margins of the presets and of Table 3.1
(+0, +1, +2 samples); ``--select`` runs the selection (about a minute) and prints every
admissible design with its tracking cost.
"""
from __future__ import annotations

from typing import Dict, List, NamedTuple, Tuple

import control as ct
import numpy as np

from hfd_control.core.plant import PlantParams

#: (f_c [Hz], r) chosen by :func:`select_preset` per CANopen rate [Hz]
PRESET_DESIGNS: Dict[float, Tuple[float, float]] = {1000.0: (40.0, 0.5), 2000.0: (70.0, 0.5)}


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


#: The selection rule (:func:`select_preset`): on the loop the drives make (one sample of
#: computation delay: the torque from SYNC n's feedback acts from SYNC n + 1) phase margin >=
#: 45 deg and upper gain margin >= 6 dB; with one more sample (a late command) >= 30 deg.
DRIVE_DELAY = 1
MIN_PM_DEG, MIN_GM_DB = 45.0, 6.0
MIN_PM_LATE_DEG = 30.0
#: The grid: high crossover f_c [Hz] in 10 Hz steps up to rate / 10, zero ratio r.
RATIOS = (0.15, 0.25, 0.5, 0.75)


class TrackingCost(NamedTuple):
    """The reference scenario's tracking with a preset (allocator none, ``delay`` samples)."""

    rms_um: float       # RMS of y_d - z2 over the run [µm]
    max_um: float       # max |y_d - z2| [µm]
    max_u2_N: float     # max |u2| [N]


def rule_gains(f_c: float, r: float, plant: PlantParams = PlantParams()
               ) -> Tuple[float, float, float, float]:
    """``(K_p, K_i, K_d, T_f)`` of the module's rule for crossover ``f_c`` [Hz] and ratio r,
    rounded to three significant digits (as written in the scenario files)."""
    w = 2 * np.pi * f_c
    kd = plant.m2 * w
    kp = r * kd * w
    return tuple(float(f'{x:.3g}') for x in (kp, kp, kd, 1.0 / (6.0 * w)))


def admissible(gains, rate_hz: float) -> bool:
    """The selection rule's margins (module constants) on the drives' loop and with +1."""
    m = margins(gains, rate_hz, DRIVE_DELAY)
    if not (m.stable and m.high_crossover[1] >= MIN_PM_DEG
            and m.upper_gain_margin_dB >= MIN_GM_DB):
        return False
    late = margins(gains, rate_hz, DRIVE_DELAY + 1)
    return late.stable and late.high_crossover[1] >= MIN_PM_LATE_DEG


def tracking_cost(gains, scenario, delay: int = DRIVE_DELAY) -> TrackingCost:
    """Run ``scenario`` (allocator none) offline with PID ``gains`` and the plant's force
    delayed by ``delay`` samples (the drives' loop: ``u`` computed from sample k acts over
    sample k + delay); no force limit."""
    from hfd_control.core.factory import build_loop
    from hfd_control.core.nominal import PidGains
    kp, ki, kd, tf = gains
    sc = scenario.replace(allocator='none', controller=PidGains(kp, ki, kd, tf))
    loop = build_loop(sc).build()
    plant, traj, ctrl = loop.plant, loop.trajectory, loop.controller
    d = loop.disturbance.tolist()
    pending = [(0.0, 0.0)] * delay
    err, u2max = [], 0.0
    for k in range(loop.n_steps):
        z = plant.output()
        y_d, v_d, a_d = traj.sample(k)
        err.append(y_d - z[1])
        pending.append(ctrl.step(y_d, v_d, a_d, z[1]))
        u1, u2 = pending.pop(0)
        u2max = max(u2max, abs(u2))
        plant.update(u1, u2, d[k])
    e = np.asarray(err)
    return TrackingCost(float(np.sqrt(np.mean(e * e)) * 1e6), float(np.max(np.abs(e)) * 1e6),
                        u2max)


def select_preset(rate_hz: float, scenario=None) -> Tuple[float, float]:
    """``(f_c, r)`` of the preset for ``rate_hz``: among the grid's designs that pass
    :func:`admissible`, the smallest RMS error of ``scenario`` (default the rate's preset
    scenario file) with the drives' delay (:func:`tracking_cost`)."""
    if scenario is None:
        scenario = preset_scenario(rate_hz)
    best = None
    for f_c in np.arange(10.0, rate_hz / 10 + 1e-9, 10.0):
        for r in RATIOS:
            gains = rule_gains(f_c, r)
            if not admissible(gains, rate_hz):
                continue
            cost = tracking_cost(gains, scenario).rms_um
            if best is None or cost < best[0]:
                best = (cost, float(f_c), r)
    if best is None:
        raise ValueError(f'no PID of the grid meets the margins at {rate_hz:g} Hz')
    return best[1], best[2]


def preset_scenario(rate_hz: float):
    """The rate's preset scenario file (config/scenarios/cia402_1khz.yaml, ..._2khz.yaml)."""
    import os
    from hfd_control.core.scenario import load_scenario
    here = os.path.dirname(os.path.abspath(__file__))
    name = {1000.0: 'cia402_1khz.yaml', 2000.0: 'cia402_2khz.yaml'}[float(rate_hz)]
    return load_scenario(os.path.join(here, '..', '..', 'config', 'scenarios', name))


#: (K_p [N/m], K_i [N/(m s)], K_d [N s/m], T_f [s]) per rate [Hz] (:data:`PRESET_DESIGNS`
#: through :func:`rule_gains`, as written in config/scenarios/cia402_*.yaml); Table 3.1 at
#: 10 kHz.
PRESETS: Dict[float, Tuple[float, float, float, float]] = {
    **{rate: rule_gains(*design) for rate, design in PRESET_DESIGNS.items()},
    10000.0: (7.46e6, 4.07e6, 1.01e5, 1.39e-4),
}


def report() -> str:
    lines = []
    for rate, gains in sorted(PRESETS.items()):
        for label, r in ((f'{rate:g} Hz preset', rate),) + (
                (('Table 3.1 at 1 kHz', 1000.0), ('Table 3.1 at 2 kHz', 2000.0))
                if rate == 10000.0 else ()):
            for delay in (0, 1, 2):
                m = margins(gains, r, delay)
                fc, pm = m.high_crossover
                lines.append(f'{label:20s} delay +{delay}: stable={m.stable!s:5s} '
                             f'crossovers ' + ', '.join(f'{x:.1f} Hz' for x, _ in m.crossovers)
                             + f'; PM at {fc:.0f} Hz = {pm:.1f} deg; upper GM = '
                             f'{m.upper_gain_margin_dB:.1f} dB; min|1+L| = '
                             f'{m.stability_margin:.2f}')
    return '\n'.join(lines)


def selection_report(rate_hz: float) -> str:
    """Every admissible design of the grid at ``rate_hz`` with its margins and cost."""
    sc = preset_scenario(rate_hz)
    lines = []
    for f_c in np.arange(10.0, rate_hz / 10 + 1e-9, 10.0):
        for r in RATIOS:
            gains = rule_gains(f_c, r)
            if not admissible(gains, rate_hz):
                continue
            m1, m2 = margins(gains, rate_hz, 1), margins(gains, rate_hz, 2)
            c = tracking_cost(gains, sc)
            lines.append(f'{rate_hz:g} Hz f_c {f_c:3.0f} Hz r {r:4.2f}: +1 PM '
                         f'{m1.high_crossover[1]:5.1f} deg GM {m1.upper_gain_margin_dB:4.1f} dB, '
                         f'+2 PM {m2.high_crossover[1]:5.1f} deg; RMS {c.rms_um:6.2f} um, max '
                         f'{c.max_um:6.2f} um, max|u2| {c.max_u2_N:5.1f} N')
    f_c, r = select_preset(rate_hz, sc)
    lines.append(f'selected at {rate_hz:g} Hz: f_c {f_c:g} Hz, r {r:g} -> '
                 f'{rule_gains(f_c, r)}')
    return '\n'.join(lines)


if __name__ == '__main__':
    import argparse
    parser = argparse.ArgumentParser(
        prog='python -m hfd_control.cia402.pid_design',
        description='Margins of the CiA 402 PID presets with the drive\'s delay (+0, +1, +2 '
                    'samples), or with --select the whole selection grid of select_preset.')
    parser.add_argument('--select', action='store_true',
                        help='print every (f_c, r) candidate, its margins and tracking cost, '
                             'and the selected one (slow: one reference run per candidate)')
    if parser.parse_args().select:
        print('\n'.join(selection_report(rate) for rate in sorted(PRESET_DESIGNS)))
    else:
        print(report())
