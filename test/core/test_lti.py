"""Joins of discrete blocks (core.lti) against python-control's block-diagram algebra.

Reference: python-control 0.10 ``control.series`` / ``parallel`` / ``feedback`` / ``append`` /
``interconnect`` on the same random stable systems. ``series``, ``parallel``, ``feedback`` and
``append`` use python-control's own formulas and state order, so their matrices are compared
(1e-12 relative to the largest entry: the formulas are the same products, so the only
difference allowed is the rounding of a reassociated product); the stacks are compared with an
``interconnect`` of named signals through their frequency responses (1e-12 relative to the
largest gain: a realisation-independent check, the state orders differ).
"""
import control
import numpy as np
import pytest

from hfd_control.core.errors import ConfigError, DesignError
from hfd_control.core.lti import DiscreteStateSpace

DT = 1e-3
W = np.array([0.1, 3.0, 40.0, 700.0, 2500.0])     # [rad/s], up to 0.8 × Nyquist (3142 rad/s)
RTOL = 1e-12


def _random(rng, n, nu, ny, dt=DT, feedthrough=True) -> DiscreteStateSpace:
    """A random stable block: spectral radius 0.9 (``n`` = 0: a gain)."""
    A = rng.normal(size=(n, n))
    if n:
        A *= 0.9 / np.max(np.abs(np.linalg.eigvals(A)))
    D = rng.normal(size=(ny, nu)) if feedthrough else np.zeros((ny, nu))
    return DiscreteStateSpace(A, rng.normal(size=(n, nu)), rng.normal(size=(ny, n)), D, dt)


def _ss(b: DiscreteStateSpace, name=None, inputs=None, outputs=None):
    kw = {} if name is None else dict(name=name, inputs=inputs, outputs=outputs)
    return control.ss(b.A, b.B, b.C, b.D, b.dt, **kw)


def _assert_matrices(ours: DiscreteStateSpace, ref) -> None:
    for name in 'ABCD':
        a, r = getattr(ours, name), np.asarray(getattr(ref, name))
        assert a.shape == r.shape, name
        scale = max(1.0, float(np.max(np.abs(r), initial=0.0)))
        np.testing.assert_allclose(a, r, rtol=0, atol=RTOL * scale, err_msg=name)
    assert ours.dt == ref.dt


def _assert_freqresp(ours: DiscreteStateSpace, ref) -> None:
    mine = ours.freqresp(W)                                   # (len(W), ny, nu)
    theirs = np.moveaxis(control.frequency_response(ref, W, squeeze=False).complex, -1, 0)
    assert mine.shape == theirs.shape
    scale = float(np.max(np.abs(theirs)))
    np.testing.assert_allclose(mine, theirs, rtol=0, atol=RTOL * scale)


@pytest.mark.parametrize('seed', range(5))
def test_series_parallel_feedback_append_equal_python_control(seed):
    rng = np.random.default_rng(seed)
    a, b = _random(rng, 3, 2, 3), _random(rng, 4, 3, 2)
    _assert_matrices(a.series(b), control.series(_ss(a), _ss(b)))
    _assert_freqresp(a.series(b), control.series(_ss(a), _ss(b)))
    c = _random(rng, 2, 2, 3)
    _assert_matrices(a.parallel(c), control.parallel(_ss(a), _ss(c)))
    # feedback with feedthrough on both sides (the algebraic loop solved), both signs;
    # D scaled so that I − sign D2 D1 is well conditioned
    f = _random(rng, 2, 3, 2)
    f = DiscreteStateSpace(f.A, f.B, f.C, 0.2 * f.D, DT)
    for sign in (-1.0, 1.0):
        _assert_matrices(a.feedback(f, sign), control.feedback(_ss(a), _ss(f), sign))
        _assert_freqresp(a.feedback(f, sign), control.feedback(_ss(a), _ss(f), sign))
    sq = _random(rng, 3, 2, 2)
    sq = DiscreteStateSpace(sq.A, sq.B, sq.C, 0.3 * sq.D, DT)
    _assert_matrices(sq.feedback(), control.feedback(_ss(sq), np.eye(2)))
    _assert_matrices(a.append(b), control.append(_ss(a), _ss(b)))


@pytest.mark.parametrize('seed', range(5))
def test_stacks_and_gains_equal_an_interconnect_of_named_signals(seed):
    rng = np.random.default_rng(10 + seed)
    a, b = _random(rng, 3, 2, 2), _random(rng, 2, 2, 3)
    # stack_outputs: one input u (2) to both, outputs [a(u); b(u)]
    ref = control.interconnect(
        [_ss(a, 'a', ['a_u0', 'a_u1'], ['a_y0', 'a_y1']),
         _ss(b, 'b', ['b_u0', 'b_u1'], ['b_y0', 'b_y1', 'b_y2'])],
        connections=False, inplist=[['a.a_u0', 'b.b_u0'], ['a.a_u1', 'b.b_u1']],
        outlist=['a.a_y0', 'a.a_y1', 'b.b_y0', 'b.b_y1', 'b.b_y2'])
    _assert_freqresp(a.stack_outputs(b), ref)
    # stack_inputs: inputs [u1 (2); u2 (3)], output a(u1) + c(u2)
    c = _random(rng, 4, 3, 2)
    ref = control.interconnect(
        [_ss(a, 'a', ['a_u0', 'a_u1'], ['a_y0', 'a_y1']),
         _ss(c, 'c', ['c_u0', 'c_u1', 'c_u2'], ['c_y0', 'c_y1'])],
        connections=False, inplist=['a.a_u0', 'a.a_u1', 'c.c_u0', 'c.c_u1', 'c.c_u2'],
        outlist=[['a.a_y0', 'c.c_y0'], ['a.a_y1', 'c.c_y1']])
    _assert_freqresp(a.stack_inputs(c), ref)
    # a gain in series: y = K a(u)
    K = rng.normal(size=(3, 2))
    _assert_matrices(a.series(DiscreteStateSpace.static(K, DT)),
                     control.series(_ss(a), control.ss([], [], [], K, DT)))


def test_reorder_states_is_a_permutation_with_the_same_response():
    rng = np.random.default_rng(3)
    a = _random(rng, 4, 2, 3)
    r = a.reorder_states([2, 0, 3, 1])
    np.testing.assert_array_equal(r.A, a.A[np.ix_([2, 0, 3, 1], [2, 0, 3, 1])])
    np.testing.assert_array_equal(r.C, a.C[:, [2, 0, 3, 1]])
    _assert_freqresp(r, _ss(a))
    with pytest.raises(ConfigError, match=r'permutation of 0..3, got \[0, 0, 1, 2\]'):
        a.reorder_states([0, 0, 1, 2])


def test_joins_with_empty_blocks_keep_the_shapes():
    rng = np.random.default_rng(4)
    a = _random(rng, 3, 1, 2)
    gain = DiscreteStateSpace.static(np.eye(2), DT)
    s = gain.stack_inputs(a)                      # [u0 (2); v] -> u0 + a(v), as core.forecast
    assert (s.n_states, s.n_inputs, s.n_outputs) == (3, 3, 2)
    np.testing.assert_array_equal(s.D, np.hstack([np.eye(2), a.D]))
    nothing = DiscreteStateSpace.static(np.zeros((0, 1)), DT)   # swallows one input
    t = a.append(nothing)
    assert (t.n_states, t.n_inputs, t.n_outputs) == (3, 2, 2)
    np.testing.assert_array_equal(t.B[:, 1], 0.0)


@pytest.mark.parametrize('op, other, message', [
    ('series', dict(nu=3, ny=1), r"series: the first block's outputs \(2\) must match the "
     r"second block's inputs \(3\)"),
    ('parallel', dict(nu=2, ny=1), r"parallel: the first block's inputs \(1\) must match the "
     r"second block's inputs \(2\)"),
    ('parallel', dict(nu=1, ny=3), r"parallel: the first block's outputs \(2\) must match the "
     r"second block's outputs \(3\)"),
    ('feedback', dict(nu=3, ny=1), r"feedback: the forward block's outputs \(2\) must match the "
     r"feedback block's inputs \(3\)"),
    ('feedback', dict(nu=2, ny=2), r"feedback: the feedback block's outputs \(2\) must match "
     r"the forward block's inputs \(1\)"),
    ('stack_outputs', dict(nu=2, ny=1), r"stack_outputs: the first block's inputs \(1\) must "
     r'match'),
    ('stack_inputs', dict(nu=1, ny=1), r"stack_inputs: the first block's outputs \(2\) must "
     r'match'),
])
def test_mismatched_signal_counts_are_named(op, other, message):
    rng = np.random.default_rng(5)
    a = _random(rng, 2, 1, 2)
    with pytest.raises(ValueError, match=message):       # ConfigError is a ValueError
        getattr(a, op)(_random(rng, 2, other['nu'], other['ny']))


@pytest.mark.parametrize('op', ['series', 'parallel', 'feedback', 'append', 'stack_outputs',
                                'stack_inputs'])
def test_different_sample_times_are_refused(op):
    rng = np.random.default_rng(6)
    a = _random(rng, 2, 2, 2)
    b = _random(rng, 2, 2, 2, dt=2e-3)
    with pytest.raises(ConfigError, match=rf'{op}: sample times differ \(0.001 s and 0.002 s\)'):
        getattr(a, op)(b)
    with pytest.raises(ConfigError, match=rf'{op}: the (second|feedback) block must be a '
                                          r'DiscreteStateSpace, got ndarray'):
        getattr(a, op)(np.eye(2))


def test_feedback_without_a_solution_is_a_design_error():
    # D1 = 1, D2 = 1, sign +1: I − D2 D1 = 0, the loop y = u + y has no solution
    one = DiscreteStateSpace.static([[1.0]], DT)
    with pytest.raises(DesignError, match='I - sign D2 D1 is singular'):
        one.feedback(one, sign=1.0)
