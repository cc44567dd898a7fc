"""The generated closed-form kernel (gbmpc._kernels_generated via gbmpc.kernels) vs Pinocchio."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import oracle
from gbmpc import _kernels_generated, kernels
from gbmpc.model import Biped, BipedParams

ROOT = Path(__file__).resolve().parents[1]
N_STATES = 250

PARAMS = {
    "table1": BipedParams(),
    "heavy_torso": BipedParams(
        m_body=31.0,
        m_thigh=6.5,
        m_shank=3.2,
        l_body=0.62,
        l_thigh=0.47,
        l_shank=0.36,
        c_body=0.31,
        c_thigh=0.43,
        c_shank=0.64,
        I_body=1.37,
        I_thigh=0.118,
        I_shank=0.031,
        ankle_height=0.07,
        gravity=9.79,
    ),
    "light_long_legs": BipedParams(
        m_body=8.0,
        m_thigh=4.0,
        m_shank=2.5,
        l_body=0.35,
        l_thigh=0.55,
        l_shank=0.6,
        c_body=0.72,
        c_thigh=0.28,
        c_shank=0.37,
        I_body=0.05,
        I_thigh=0.21,
        I_shank=0.09,
        foot_toe=0.2,
        foot_heel=0.05,
        ankle_height=0.12,
        gravity=3.71,
    ),
}


def _states(seed: int, k: int = N_STATES):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (k, 5))
    qd = rng.normal(0.0, 3.0, (k, 5))
    return q, qd


def _assert_close_scaled(got, ref, tol=1e-12):
    """|got - ref| <= tol * max(1, |ref|_inf of the state), state by state."""
    got, ref = np.asarray(got), np.asarray(ref)
    axes = tuple(range(1, ref.ndim))
    scale = np.maximum(1.0, np.abs(ref).max(axis=axes, keepdims=True))
    err = np.abs(got - ref) / scale
    assert err.max() <= tol, f"max scaled error {err.max():.3e} > {tol:.1e}"


@pytest.fixture(scope="module", params=sorted(PARAMS))
def biped(request):
    return Biped(PARAMS[request.param])


@pytest.mark.parametrize("mode", ["L", "R"])
def test_mass_matrix_batch_matches_pinocchio(biped, mode):
    q, _ = _states(1)
    got = biped.mass_matrix_batch(q, mode)
    ref = np.stack([biped.mass_matrix(x, mode) for x in q])
    assert got.shape == (N_STATES, 5, 5)
    # M is O(1-10) kg m^2: plain absolute tolerance
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(got, np.swapaxes(got, 1, 2))


@pytest.mark.parametrize("mode", ["L", "R"])
def test_bias_batch_matches_pinocchio(biped, mode):
    q, qd = _states(2)
    got = biped.bias_batch(q, qd, mode)
    ref = np.stack([biped.bias(x, y, mode) for x, y in zip(q, qd, strict=True)])
    assert got.shape == (N_STATES, 5)
    _assert_close_scaled(got, ref, 1e-12)
    # gravity alone (q̇ = 0) is O(100) N m; still at round-off
    got0 = biped.bias_batch(q, np.zeros_like(q), mode)
    ref0 = np.stack([biped.bias(x, np.zeros(5), mode) for x in q])
    _assert_close_scaled(got0, ref0, 1e-12)


@pytest.mark.parametrize("mode", ["L", "R"])
def test_inverse_dynamics_batch_matches_rnea(biped, mode):
    q, qd = _states(3, 60)
    v = np.random.default_rng(4).normal(0.0, 5.0, q.shape)
    got = biped.inverse_dynamics_batch(q, qd, v, mode)
    ref = np.stack([biped.inverse_dynamics(*x, mode) for x in zip(q, qd, v, strict=True)])
    _assert_close_scaled(got, ref, 1e-12)


def test_reference_loop_and_kernel_match_the_oracle(biped):
    """Both the Pinocchio reference loop and the generated kernel against tests/oracle.py."""
    q, qd = _states(5, 20)
    p = biped.params
    M_ref = np.stack([oracle.dynamics(p, x, np.zeros(5), "L")[0] for x in q])
    h_ref = np.stack([oracle.dynamics(p, x, y, "L")[1] for x, y in zip(q, qd, strict=True)])
    np.testing.assert_allclose(kernels.mass_matrix_L_reference(biped, q), M_ref, atol=1e-9)
    _assert_close_scaled(kernels.bias_L_reference(biped, q, qd), h_ref, 1e-11)
    np.testing.assert_allclose(kernels.mass_matrix_L(biped, q), M_ref, atol=1e-9)
    _assert_close_scaled(kernels.bias_L(biped, q, qd), h_ref, 1e-11)


def test_param_vector_order():
    p = BipedParams(I_thigh=0.3, gravity=9.5)
    vec = kernels.param_vector(p)
    assert kernels.PARAM_NAMES == _kernels_generated.PARAM_NAMES
    assert len(vec) == len(kernels.PARAM_NAMES) == 13
    named = dict(zip(kernels.PARAM_NAMES, vec, strict=True))
    assert named["I_thigh"] == 0.3
    assert named["I_body"] == pytest.approx(p.m_body * p.l_body**2 / 12)
    assert named["g"] == 9.5
    assert named["c_shank"] == p.c_shank


def test_shapes_and_chunking():
    biped = Biped()
    p = kernels.param_vector(biped.params)
    # more states than one block of the generated kernel, and a ragged last block
    k = 2 * _kernels_generated.CHUNK + 17
    q, qd = _states(6, k)
    M = _kernels_generated.mass_matrix_L(q, p)
    h = _kernels_generated.bias_L(q, qd, p)
    assert M.shape == (k, 5, 5) and h.shape == (k, 5)
    for i in (0, _kernels_generated.CHUNK - 1, _kernels_generated.CHUNK, k - 1):
        np.testing.assert_allclose(M[i], biped.mass_matrix(q[i], "L"), atol=1e-12)
        _assert_close_scaled(h[i][None], biped.bias(q[i], qd[i], "L")[None])
    # a single state and an empty batch
    assert _kernels_generated.mass_matrix_L(q[0], p).shape == (5, 5)
    assert _kernels_generated.bias_L(q[0], qd[0], p).shape == (5,)
    assert _kernels_generated.mass_matrix_L(np.zeros((0, 5)), p).shape == (0, 5, 5)
    assert biped.mass_matrix_batch(q[0], "R").shape == (1, 5, 5)
    with pytest.raises(ValueError, match=r"^q must have shape \(k, 5\)"):
        kernels.mass_matrix_L(biped, np.zeros((3, 4)))
    with pytest.raises(ValueError, match=r"^q and qd must have the same shape"):
        kernels.bias_L(biped, np.zeros((3, 5)), np.zeros((2, 5)))


@settings(max_examples=40, deadline=None)
@given(
    masses=st.tuples(*[st.floats(0.5, 40.0)] * 3),
    lengths=st.tuples(*[st.floats(0.1, 1.0)] * 3),
    coms=st.tuples(*[st.floats(0.05, 0.95)] * 3),
    inertia_scale=st.tuples(*[st.floats(0.01, 3.0)] * 3),
    seed=st.integers(0, 2**32 - 1),
    mode=st.sampled_from(["L", "R"]),
)
def test_property_random_parameters(masses, lengths, coms, inertia_scale, seed, mode):
    (mb, mt, ms), (lb, lt, ls), (cb, ct, cs) = masses, lengths, coms
    params = BipedParams(
        m_body=mb,
        m_thigh=mt,
        m_shank=ms,
        l_body=lb,
        l_thigh=lt,
        l_shank=ls,
        c_body=cb,
        c_thigh=ct,
        c_shank=cs,
        I_body=inertia_scale[0] * mb * lb**2 / 12,
        I_thigh=inertia_scale[1] * mt * lt**2 / 12,
        I_shank=inertia_scale[2] * ms * ls**2 / 12,
    )
    biped = Biped(params)
    q, qd = _states(seed, 8)
    M = biped.mass_matrix_batch(q, mode)
    h = biped.bias_batch(q, qd, mode)
    M_ref = np.stack([biped.mass_matrix(x, mode) for x in q])
    h_ref = np.stack([biped.bias(x, y, mode) for x, y in zip(q, qd, strict=True)])
    _assert_close_scaled(M, M_ref, 1e-12)
    _assert_close_scaled(h, h_ref, 1e-12)


def _load_generator():
    path = ROOT / "tools" / "generate_kernels.py"
    spec = importlib.util.spec_from_file_location("_generate_kernels", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_generated_file_is_fresh():
    """The committed module equals a fresh regeneration (takes a few seconds of sympy)."""
    gen = _load_generator()
    fresh = gen.render()
    committed = (ROOT / "src" / "gbmpc" / "_kernels_generated.py").read_text()
    assert committed == fresh, "stale: run .venv/bin/python tools/generate_kernels.py"
    assert "import sympy" not in committed and "from sympy" not in committed
    assert gen.PARAM_NAMES == _kernels_generated.PARAM_NAMES
