"""Bad input to ``python -m hfd_sim.run`` (issue 13, item 6): each case is refused before anything
runs, with one line naming the field, the value and what is allowed, and rc 2.

Every case here ran before (NaN metrics with rc 0, P_total 6e14 W, a run at 10 Hz) or ended in a
traceback. ``main`` is called in-process (no ROS node is started: the checks come first).
"""
import math
import tracemalloc

import pytest

from hfd_control.core import factory, input_checks as ic
from hfd_control.core.errors import ConfigError, DesignError
from hfd_control.core.scenario import load_scenario
from hfd_sim import run

BASE = str(load_scenario().source)


def refused(capsys, argv):
    """rc and the stderr lines of ``hfd_sim.run.main(argv)``; asserts one line, no traceback."""
    rc = run.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert 'Traceback' not in err[0]
    return rc, err[0]


def scenario(tmp_path, text, name='s.yaml'):
    p = tmp_path / name
    p.write_text(f'base: {BASE}\n' + text)
    return str(p)


@pytest.mark.parametrize('text, fragments', [
    # NaN metrics with rc 0 before (the disturbance is on from 1 s: --duration 1.2)
    ('disturbance: {dc_N: .nan}\n', ['disturbance.dc_N', 'nan', 'finite number']),
    ('disturbance:\n  harmonics:\n    - {amplitude_N: 100.0, frequency_hz: 10.0, '
     'phase_rad: .nan}\n', ['disturbance.harmonics[0].phase_rad', 'nan', 'finite number']),
    ('plant: {m1_kg: .inf}\n', ['plant.m1_kg', 'inf', 'finite number']),
    ('controller: {kp_N_per_m: "-inf"}\n', ['controller.kp_N_per_m', "'-inf'", 'finite']),
    ('saturation: {force_limit_N: .nan}\n', ['saturation.force_limit_N', 'nan', 'finite']),
    # the last of two keys won silently (a run at 10 Hz)
    ('rate_hz: 10000.0\nrate_hz: 10.0\n', ["duplicate key 'rate_hz'", 'line 3', 'once']),
    ('plant:\n  m1_kg: 600.0\n  m1_kg: 616.2\n', ["duplicate key 'm1_kg'", 'line 4']),
    # tracebacks before
    ('allocator: pb\n', ['allocator must be a mapping', "'pb'", 'allocator: {kind: pb}']),
    ('disturbance: [1, 2]\n', ['disturbance must be a mapping', '[1, 2]']),
    ('disturbance:\n  harmonics:\n    - null\n',
     ['disturbance.harmonics[0] must be a mapping', 'null', 'amplitude_N']),
    ('disturbance:\n  harmonics:\n    - {phase_rad: 1.0}\n',
     ['disturbance.harmonics[0] needs amplitude_N and frequency_hz']),
    ('disturbance:\n  harmonics: 3\n', ['disturbance.harmonics must be a list', '3']),
    ('allocator: {pb: 5}\n', ['allocator.pb must be a mapping', '5']),
    # design checks: H0 above Nyquist gave P_total 6e14 W
    ('allocator: {pb: {h0_cutoff_hz: 6000.0}}\n',
     ['allocator.pb.h0_cutoff_hz = 6000 Hz', 'Nyquist frequency 5000 Hz', '< 5000 Hz']),
    ('disturbance: {noise_cutoff_hz: 5000.0}\n', ['disturbance.noise_cutoff_hz', '5000']),
    # Table 3.1 PID at 1 kHz: unstable (docs/design_basis.md §3)
    ('rate_hz: 1000.0\nallocator: {pb: {h0_cutoff_hz: 60.0}}\n',
     ['controller:', 'unstable at rate_hz 1000 Hz', 'spectral radius', 'allowed < 1']),
    # K_AL = 270 (thesis) puts a root of θ at +0.48 ± 55j (docs/design_basis.md §3)
    ('allocator: {pb: {k_al: 270.0}}\n', ['K_AL = 270', 'θ(s) unstable', 'allocator.pb.k_al <']),
    ('allocator: {kind: smb, smb: {kz: 1.0e+8}}\n',
     ['allocator.smb', 'unstable', 'lower allocator.smb.kz']),
])
def test_bad_scenario_is_one_line_rc_2(tmp_path, capsys, text, fragments):
    rc, line = refused(capsys, ['--scenario', scenario(tmp_path, text), '--allocator',
                                'smb' if 'smb' in text else 'pb', '--duration', '1.2', '--json'])
    assert rc == 2
    for f in fragments:
        assert f in line, line


def test_loading_is_data_only_and_the_design_check_is_its_own_step(tmp_path):
    # K_AL = 270 (thesis) puts a root of θ at +0.48 ± 55j (docs/design_basis.md §3): the file
    # loads (no design is built while loading, issue 20); check_design, the step every entry
    # point runs before it builds (hfd_sim.run, the nodes' scenario_from_params), refuses it
    sc = load_scenario(scenario(tmp_path, 'allocator: {pb: {k_al: 270.0}}\n'), allocator='pb')
    assert sc.pb.k_al == 270.0
    with pytest.raises(DesignError, match='θ\\(s\\) unstable'):
        factory.check_design(sc)
    from hfd_control.nodes.params import scenario_from_params
    values = {'scenario_file': str(sc.source), 'allocator': 'pb', 'force_limit_N': 0.0,
              'duration_s': 0.0}
    with pytest.raises(DesignError, match='θ\\(s\\) unstable'):
        scenario_from_params(values)


def test_binary_file_and_directory(tmp_path, capsys):
    blob = tmp_path / 'blob.yaml'
    blob.write_bytes(bytes(range(256)) * 4)
    rc, line = refused(capsys, ['--scenario', str(blob), '--allocator', 'none'])
    assert rc == 2 and 'is a binary file (NUL byte at offset 0)' in line
    latin = tmp_path / 'latin.yaml'
    latin.write_bytes(b'rate_hz: 1\xe9\n')
    rc, line = refused(capsys, ['--scenario', str(latin), '--allocator', 'none'])
    assert rc == 2 and 'not UTF-8 text (byte 0xe9 at offset 10)' in line
    rc, line = refused(capsys, ['--scenario', str(tmp_path), '--allocator', 'none'])
    assert rc == 2 and 'is a directory' in line


def test_record_into_an_existing_bag(tmp_path, capsys):
    (tmp_path / 'old.mcap').write_bytes(b'x')        # BagWriteError traceback before
    rc, line = refused(capsys, ['--backend', 'ros', '--allocator', 'none', '--record',
                                str(tmp_path)])
    assert rc == 2 and 'exists and is not an empty directory' in line


def test_too_short_duration(capsys):
    rc, line = refused(capsys, ['--allocator', 'none', '--duration', '1e-9'])
    assert rc == 2
    assert 'duration 1e-09 s is shorter than one sample (dt = 0.0001 s' in line
    assert 'allowed: duration_s >= 0.0001 s' in line


def test_graph_rate_must_be_whole_nanoseconds(tmp_path, capsys):
    # 1e9 / 10007 = 99930.049 ns: the nodes raised ValueError in their constructors
    rc, line = refused(capsys, ['--backend', 'ros', '--allocator', 'none', '--scenario',
                                scenario(tmp_path, 'rate_hz: 10007.0\n')])
    assert rc == 2
    assert 'rate_hz 10007 Hz' in line and 'dt = 99930.049 ns' in line
    assert 'e.g. 10000 Hz or 12500 Hz' in line        # 1e9/10000 and 1e9/12500 are whole
    ic.check_graph_rate(load_scenario())               # 10 kHz: 100000 ns, accepted


def test_memory_estimate_refuses_with_the_number():
    """3600 s (the advertised maximum) died with MemoryError after 35 s; start_s 1e9 tried to
    allocate 73 TiB. With 8 GiB available both are refused before anything is built."""
    gib = 1 << 30
    sc = load_scenario(allocator='none', duration_s=3600.0)
    with pytest.raises(ConfigError) as exc:
        ic.check_resources(sc, 'offline', available=8 * gib)
    msg = str(exc.value)
    assert '36,000,000 samples' in msg and '8.0 GiB available' in msg
    need = 36_000_000 * ic.BYTES_OFFLINE
    assert f'{need / gib:.1f} GiB' in msg
    far = load_scenario(allocator='none').replace(
        trajectory=load_scenario().trajectory.__class__(start=1e9))
    with pytest.raises(ConfigError, match=r'10,000,000,056,200 samples .* PiB'):
        ic.check_resources(far, 'ros', available=8 * gib)
    line = ic.check_resources(load_scenario(), 'offline', available=8 * gib)
    assert line.startswith('56,200 samples') and 'MiB' in line


def test_memory_estimate_matches_a_measured_run():
    """The offline bytes-per-sample constant against tracemalloc on this code: the peak of a
    2 s and a 1 s run differ by the per-sample cost (1471 B for PB, 1584 B for the optimal
    allocator with the causal limit in the metrics); the estimate must be within -5 % / +25 %
    of PB's (it is set from the optimal allocator's, the largest)."""
    from hfd_control.core.simulation import build_loop, result_metrics, run_loop
    peaks = {}
    for dur in (1.0, 2.0):
        sc = load_scenario(allocator='pb', duration_s=dur)
        tracemalloc.start()
        loop = build_loop(sc)
        log = run_loop(loop)
        result_metrics(sc, log, loop.plant)
        peaks[dur] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    measured = (peaks[2.0] - peaks[1.0]) / 10_000
    print(f'\nmeasured {measured:.0f} B/sample, estimate {ic.BYTES_OFFLINE} B/sample')
    assert 0.95 * measured <= ic.BYTES_OFFLINE <= 1.25 * measured


def test_loop_radius_agrees_with_python_control():
    """The controller check against an independent computation: python-control's closed loop
    of the same ZOH plant and Tustin PID (hfd_control.cia402.pid_design,
    docs/design_basis.md §3)."""
    import control as ct
    from hfd_control.cia402.pid_design import PRESETS, loop
    for rate, gains in ((1000.0, PRESETS[10000.0]), (2000.0, PRESETS[10000.0]),
                        (10000.0, PRESETS[10000.0]), (1000.0, PRESETS[1000.0])):
        poles = ct.poles(ct.feedback(loop(gains, rate), 1))
        ref = float(max(abs(poles)))
        kp, ki, kd, tf = gains
        sc = load_scenario(allocator='none').replace(
            rate_hz=rate, controller=load_scenario().controller.__class__(kp, ki, kd, tf),
            pb=load_scenario().pb.__class__(h0_cutoff_hz=60.0))
        assert factory.controller_loop_radius(sc) == pytest.approx(ref, abs=1e-6)
        assert (ref < 1.0) == (rate != 1000.0 or gains == PRESETS[1000.0])


def test_shipped_scenarios_pass_the_design_checks():
    for name in ('thesis_table_3_2.yaml', 'cia402_1khz.yaml', 'cia402_2khz.yaml'):
        for alloc in ('none', 'smb', 'pb'):
            sc = load_scenario(run.preset_scenario({'thesis_table_3_2.yaml': 10000.0,
                                                    'cia402_1khz.yaml': 1000.0,
                                                    'cia402_2khz.yaml': 2000.0}[name]),
                               allocator=alloc)
            assert factory.controller_loop_radius(sc) < 1.0
            assert factory.allocator_loop_radius(sc) < 1.0


def test_nan_in_code_built_scenario():
    sc = load_scenario()
    with pytest.raises(ConfigError, match='disturbance.dc must be a finite number, got nan'):
        sc.replace(disturbance=sc.disturbance.__class__(dc=math.nan))


def test_yaml_aliases_are_walked_once(tmp_path):
    """A 'billion laughs' file: 9 levels of 9 aliases would be 9^9 visits without the memo."""
    lines = ['a0: &a0 [1.0]']
    for i in range(1, 10):
        lines.append(f'a{i}: &a{i} [' + ', '.join([f'*a{i - 1}'] * 9) + ']')
    p = tmp_path / 'lol.yaml'
    p.write_text('\n'.join(lines) + '\n')
    with pytest.raises(ConfigError, match='unknown key'):
        load_scenario(p)
