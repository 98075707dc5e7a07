"""Benchmark: the allocators on machines that are not the model (issue 18). Figures, not
assertions.

For every machine of :data:`FAMILY` (the three of issue 18, then a held-out family fixed before
any figure was looked at: parameters -30 ... +40 %, a further resonance in 300-900 Hz, Coulomb
friction, a 1-2 kHz current loop) it runs the reference scenario (offline, cut, raw limits on):

* ``model``: none, pb and optimal designed on the model (``plant:`` = thesis Table 2.1);
* ``identified``: an excitation run on the machine (``identify_excitation.yaml``), the two-mass
  model identified from it (core.identification), then none, pb and optimal designed on that.

Per row: RMS and max error [µm] and their ratio to none of the same design, P_total, the
machine's floor P_opt and their ratio, max |u1| [N], the leak counter (samples) and
``accuracy_promise_kept``. The targets: ratios <= 1.03, |u1| <= 444 N, optimal <= 3x the floor.

Run: ``.venv/bin/python test/bench/bench_machine_family.py [NAME ...]`` (~25 s per machine).
"""
import sys
import time
from pathlib import Path

from hfd_control.core.identification import identify_log
from hfd_control.core.scenario import _read_with_base, scenario_from_dict
from hfd_control.core.simulation import run_offline

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / 'config' / 'scenarios'
K = 3.1469
M1, M2, B1, B2, C = 616.2, 46.3, 44.8, 83.3, 5777.2

#: name -> machine: section. The first three are issue 18's; the H* were fixed before any run.
FAMILY = {
    'damping x2': {'b1_kg_per_s': 2 * B1, 'b2_kg_per_s': 2 * B2, 'c_kg_per_s': 2 * C},
    'k -25 %': {'k_N_per_um': 0.75 * K},
    'm1 -30 %': {'m1_kg': 0.7 * M1},
    'H1': {'m1_kg': 1.4 * M1, 'k_N_per_um': 0.7 * K,
           'modes': [{'frequency_hz': 350.0, 'damping_ratio': 0.03}]},
    'H2': {'m2_kg': 1.4 * M2, 'c_kg_per_s': 0.7 * C, 'b1_kg_per_s': 1.4 * B1,
           'current_loop_hz': 1000.0},
    'H3': {'k_N_per_um': 1.4 * K, 'm1_kg': 0.8 * M1, 'coulomb_N': 20.0,
           'modes': [{'frequency_hz': 847.0, 'damping_ratio': 0.01}]},
    'H4': {'b2_kg_per_s': 0.7 * B2, 'c_kg_per_s': 1.4 * C, 'm2_kg': 0.7 * M2,
           'current_loop_hz': 2000.0, 'modes': [{'frequency_hz': 487.0, 'damping_ratio': 0.02}]},
    'H5': {'m1_kg': 0.7 * M1, 'm2_kg': 0.7 * M2, 'b1_kg_per_s': 0.7 * B1,
           'b2_kg_per_s': 0.7 * B2, 'c_kg_per_s': 0.7 * C, 'k_N_per_um': 0.7 * K,
           'coulomb_N': 10.0, 'current_loop_hz': 1500.0},
    'H6': {'m1_kg': 1.4 * M1, 'm2_kg': 1.4 * M2, 'b1_kg_per_s': 1.4 * B1,
           'b2_kg_per_s': 1.4 * B2, 'c_kg_per_s': 1.4 * C, 'k_N_per_um': 1.4 * K,
           'coulomb_N': 15.0, 'current_loop_hz': 1200.0,
           'modes': [{'frequency_hz': 400.0, 'damping_ratio': 0.02}]},
    # a screw-side mode (body: rotary, the leak counter's rotary balance sees it), fixed
    # before its first run: 60 kg at 600 Hz on m1 (peak 600 sqrt(1 + 60/739) = 624 Hz)
    'H7 rotary mode': {'m1_kg': 1.2 * M1, 'k_N_per_um': 0.85 * K,
                       'modes': [{'frequency_hz': 600.0, 'damping_ratio': 0.02,
                                  'mass_kg': 60.0, 'body': 'rotary'}]},
}


def _scenario(name: str, machine: dict):
    data = _read_with_base(SCENARIOS / name, ())
    data['machine'] = machine
    return scenario_from_dict(data, str(SCENARIOS / name))


def machine_rows(name: str, machine: dict):
    sc0 = _scenario('thesis_table_3_2.yaml', machine)
    sci = _scenario('identify_excitation.yaml', machine)
    ident = identify_log(sci, run_offline(sci).log)
    rows = []
    for design, plant in (('model', sc0.plant), ('identified', ident.plant)):
        ref = None
        for alloc in ('none', 'pb', 'optimal'):
            m = run_offline(sc0.replace(allocator=alloc, plant=plant)).metrics
            ref = ref or m
            rows.append((name, design, alloc, m, ref))
    return rows, ident


def _row(name, design, alloc, m, ref) -> str:
    leak = m.get('null_space_leak_samples', '-')
    kept = m.get('accuracy_promise_kept', '-')
    return (f'{name:11s} {design:10s} {alloc:8s} {m["rms_err_um"]:7.3f} '
            f'{m["rms_err_um"] / ref["rms_err_um"]:6.3f} {m["max_err_um"]:7.2f} '
            f'{m["max_err_um"] / ref["max_err_um"]:6.3f} {m["P_total_W"]:8.3f} '
            f'{m["P_opt_W"]:6.3f} {m["P_total_W"] / m["P_opt_W"]:7.2f} '
            f'{m["max_raw_force_N"][0]:5.0f} {leak!s:>6} {kept!s:>5}')


def main(names) -> None:
    print(f'{"machine":11s} {"design":10s} {"alloc":8s} {"RMS":>7s} {"ratio":>6s} '
          f'{"max":>7s} {"ratio":>6s} {"P [W]":>8s} {"P_opt":>6s} {"P/Popt":>7s} '
          f'{"|u1|":>5s} {"leak#":>6s} {"kept":>5s}')
    for name in names:
        t0 = time.perf_counter()
        rows, ident = machine_rows(name, FAMILY[name])
        for row in rows:
            print(_row(*row), flush=True)
        p = ident.plant
        print(f'{"":11s} identified m1 {p.m1:.1f} m2 {p.m2:.2f} b1 {p.b1:.1f} b2 {p.b2:.1f} '
              f'c {p.c:.0f} k {p.k / 1e6:.4f} N/um; unmodelled above 100 Hz: '
              f'{ident.fit["unmodelled_dynamics_above_band"]} '
              f'({time.perf_counter() - t0:.0f} s)', flush=True)


if __name__ == '__main__':
    main(sys.argv[1:] or list(FAMILY))
