"""The simulated machine (core.machine, scenario key ``machine:``) against closed forms."""
import numpy as np
import pytest

from hfd_control.core.errors import ConfigError
from hfd_control.core.factory import build_loop
from hfd_control.core.machine import MachineParams, MachinePlant, Mode
from hfd_control.core.plant import PlantParams, TwoMassPlant
from hfd_control.core.scenario import scenario_from_dict
from hfd_control.core.simulation import run_loop

DT = 1e-4


def test_absent_machine_is_the_model_and_missing_keys_are_the_models():
    sc = scenario_from_dict({})
    plant = build_loop(sc).plant
    assert type(plant) is TwoMassPlant and plant.params == sc.plant
    sc = scenario_from_dict({'plant': {'m1_kg': 500.0}, 'machine': {'k_N_per_um': 2.0}})
    assert sc.machine.plant == PlantParams(m1=500.0, k=2.0e6)      # m1 from plant:, k its own
    assert 'machine=' in repr(sc) and 'machine=' not in repr(scenario_from_dict({}))


@pytest.mark.parametrize('machine, words', [
    ({'mass_kg': 3.0}, ('unknown key', 'mass_kg', 'allowed', 'modes')),
    ({'m2_kg': -1.0}, ('machine.m2_kg', '> 0')),
    ({'modes': [{'frequency_hz': 400.0}]}, ('machine.modes[0]', 'damping_ratio')),
    ({'modes': [{'frequency_hz': 400.0, 'damping_ratio': 1.2}]}, ('damping_ratio', '[0, 1)')),
    ({'coulomb_N': -3.0}, ('machine.coulomb_N', '>= 0')),
    ({'current_loop_hz': 'fast'}, ('machine.current_loop_hz', 'number')),
    ([1, 2], ('machine must be a mapping',)),
    ({'modes': [{'frequency_hz': 400.0, 'damping_ratio': 0.02, 'body': 'screw'}]},
     ('body must be one of table, rotary', "'screw'")),
    # 4900 Hz with the default 10 % body peaks at 4900 sqrt(1.1) = 5139 Hz > 5 kHz Nyquist
    ({'modes': [{'frequency_hz': 4900.0, 'damping_ratio': 0.02}]},
     ('machine.modes[0]', 'resonance peak at 5139', 'Nyquist frequency 5000 Hz')),
])
def test_bad_machine_refused_with_what_is_allowed(machine, words):
    with pytest.raises(ConfigError) as err:
        scenario_from_dict({'machine': machine})
    for w in words:
        assert w in str(err.value)


def test_an_undamped_mode_is_a_vibration_absorber_zero_at_its_frequency():
    # Den Hartog: a body m_r on a spring k_r = m_r w_r^2 (no damping) pins its host at w_r,
    # so z2/u2 has a zero at exactly w_r; its mass defaults to 10 % of m2
    f_r = 400.0
    mp = MachineParams(modes=(Mode(f_r, 0.0),))
    assert mp.mode_masses() == pytest.approx((0.1 * 46.3,), rel=1e-12)
    A, B = mp.state_space()
    s = 2j * np.pi * f_r
    g22 = np.linalg.solve(s * np.eye(len(A)) - A, B[:, 1])[1]
    A0, B0 = PlantParams().state_space()[:2]
    g22_two_mass = np.linalg.solve(s * np.eye(4) - A0, B0[:, 1])[1]
    assert abs(g22) < 1e-9 * abs(g22_two_mass)                 # round-off of a 6x6 solve


def test_a_rotary_mode_pins_the_rotating_mass_and_a_fast_current_loop_is_allowed():
    # body: rotary hangs the body on m1: z1/u1 has the absorber zero at w_r, z2/u2 none there
    f_r = 400.0
    mp = MachineParams(modes=(Mode(f_r, 0.0, 30.0, body='rotary'),))
    A, B = mp.state_space()
    s = 2j * np.pi * f_r
    g = np.linalg.solve(s * np.eye(len(A)) - A, B[:, :2])
    A0, B0 = PlantParams().state_space()[:2]
    g0 = np.linalg.solve(s * np.eye(4) - A0, B0[:, :2])
    assert abs(g[0, 0]) < 1e-9 * abs(g0[0, 0])
    assert abs(g[1, 1]) > 0.5 * abs(g0[1, 1])
    # the peak sqrt(1 + m_r/m1) above frequency_hz (30 kg on 616.2 kg: 1.0241x)
    assert mp.mode_peaks_hz() == pytest.approx((f_r * np.sqrt(1 + 30.0 / 616.2),), rel=1e-12)
    # a current loop faster than the rate: its lag is sampled exactly, a real drive's is
    sc = scenario_from_dict({'rate_hz': 1000.0, 'machine': {'current_loop_hz': 2000.0}})
    assert sc.machine.current_loop_hz == 2000.0
    assert 'body' not in repr(Mode(f_r, 0.0)) and "body='rotary'" in repr(mp.modes[0])


def test_the_leak_counter_sees_a_rotary_mode_not_a_table_mode():
    # the rotary force balance (core.robust) holds m1's bodies, not the table's
    def leak(body):
        sc = scenario_from_dict({'duration_s': 1.5, 'allocator': {'kind': 'optimal'},
                                 'machine': {'modes': [{'frequency_hz': 300.0,
                                                        'damping_ratio': 0.05,
                                                        'mass_kg': 60.0, 'body': body}]}})
        from hfd_control.core.simulation import run_offline
        return run_offline(sc).metrics['null_space_leak_max_um']
    assert leak('table') < 1e-3 < leak('rotary')


def test_coulomb_friction_sticks_below_and_slides_at_the_closed_form_speed():
    fc = 30.0
    p = PlantParams(b1=5000.0, b2=5000.0)          # fast viscous settling: tau = 0.066 s
    stick = MachinePlant(MachineParams(plant=p, coulomb=fc), DT)
    for _ in range(2000):
        stick.update(0.5 * fc, 0.0, 0.0)            # less than F_c on m1, nothing on m2
    # m1 held by friction; m2 is pulled through the spring only if m1 moves: all at rest
    assert np.max(np.abs(stick.x)) < 1e-15
    slide = MachinePlant(MachineParams(plant=p, coulomb=fc), DT)
    for _ in range(20000):                          # 2 s = 30 time constants
        slide.update(40.0, 20.0, 0.0)
    # steady sliding: (b1 + b2) v = u1 + u2 - F_c for both masses
    v = (40.0 + 20.0 - fc) / (p.b1 + p.b2)
    assert slide.output()[2] == pytest.approx(v, rel=1e-9)
    assert slide.output()[3] == pytest.approx(v, rel=1e-9)
    assert slide.friction == pytest.approx(-fc, rel=1e-12)


def test_current_loop_force_is_a_first_order_lag_of_the_command():
    fcl = 1500.0
    plant = MachinePlant(MachineParams(current_loop_hz=fcl), DT)
    n = 7
    for _ in range(n):
        plant.update(100.0, -50.0, 0.0)
    tau = 1 / (2 * np.pi * fcl)
    lag = 1 - np.exp(-n * DT / tau)                 # ZOH is exact for a held command
    assert plant.x[-2] == pytest.approx(100.0 * lag, rel=1e-10)
    assert plant.x[-1] == pytest.approx(-50.0 * lag, rel=1e-10)


def test_machine_numerators_match_its_frequency_response():
    # the energy floor of a run on a machine projects on [-N2; N1] of the machine's ZOH model.
    # Polynomial forms lose digits near z = 1 (the rigid-body poles): measured 9e-8 for the
    # 4-state model and 3.5e-5 for this 8-state machine at 3 Hz, < 2e-7 from 43 Hz: 1e-4 holds
    mp = MachineParams(modes=(Mode(487.0, 0.02),), current_loop_hz=1500.0)
    plant = MachinePlant(mp, DT)
    n1, n2, den = plant.discrete_numerators()
    m = plant.model
    for f in (3.0, 43.0, 300.0, 1200.0):
        z = np.exp(2j * np.pi * f * DT)
        g = np.linalg.solve(z * np.eye(m.n_states) - m.A, m.B[:, :2])[1]
        assert np.polyval(n1, z) / np.polyval(den, z) == pytest.approx(g[0], rel=1e-4)
        assert np.polyval(n2, z) / np.polyval(den, z) == pytest.approx(g[1], rel=1e-4)


def test_an_empty_machine_runs_bit_for_bit_as_the_model():
    sc = scenario_from_dict({'duration_s': 0.05, 'allocator': {'kind': 'optimal'}})
    a = run_loop(build_loop(sc))
    b = run_loop(build_loop(sc.replace(machine=MachineParams(plant=sc.plant))))
    assert np.array_equal(a.z, b.z) and np.array_equal(a.u, b.u)
    # and the general machine with nothing added integrates the model's trajectory (the 4x4
    # ZOH of the same matrices: equal to round-off), so the shortcut above hides no error
    p = PlantParams(m1=500.0, k=2.0e6)
    two, gen = TwoMassPlant(p, DT), MachinePlant(MachineParams(plant=p), DT)
    rng = np.random.default_rng(0)
    za, zb = [], []
    for u1, u2, d in rng.normal(0.0, 100.0, (2000, 3)):
        two.update(u1, u2, d)
        gen.update(u1, u2, d)
        za.append(two.output())
        zb.append(gen.output())
    za, zb = np.array(za), np.array(zb)
    assert np.all(np.max(np.abs(za - zb), axis=0) <= 1e-9 * np.max(np.abs(za), axis=0))


def test_an_excited_controller_copies_and_pickles():
    # copy/pickle build the object without __init__: __getattr__('inner') must not recurse
    import copy
    import pickle

    from hfd_control.core.excitation import ExcitedController
    from hfd_control.core.factory import build_controller
    sc = scenario_from_dict({'duration_s': 0.01, 'excitation': {'amplitude_N': [10.0, 5.0],
                                                                't_on_s': 0.0}})
    ctrl = build_controller(sc)
    assert isinstance(ctrl, ExcitedController)
    for other in (copy.copy(ctrl), copy.deepcopy(ctrl), pickle.loads(pickle.dumps(ctrl))):
        assert other.step(0.0, 0.0, 0.0, 0.0) == ctrl.step(0.0, 0.0, 0.0, 0.0)
        ctrl.reset()
