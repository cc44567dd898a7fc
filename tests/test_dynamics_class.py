"""Every implementation of M, h, inverse dynamics and impact against one independent oracle.

Crocoddyl style: the tests are written once, in abstract base classes, against a small adapter
interface; each implementation is an adapter subclass that inherits the test classes for what
it implements (so nothing is skipped):

| implementation | M, h | inverse dynamics | impact |
| --- | --- | --- | --- |
| Pinocchio, ``gbmpc.model.Biped`` | yes | yes | yes |
| generated closed-form kernel (``gbmpc.kernels`` via ``Biped.*_batch``) | yes | yes | — |
| CasADi model of the NMPC (``gbmpc.baselines.nmpc.symbolic_model``) | yes | yes | yes |
| MuJoCo, fixed stance (``gbmpc.validate.mujoco_check.compare_dynamics``) | yes | — | — |

The oracle (tests/oracle.py) is d'Alembert / Lagrange written by hand from link vectors; it
shares no code with any implementation.  Tests run on seeded random states, both modes, and
three parameter sets (Table I, an "odd" robot with off-centre CoMs and ankle height, and a
light long-legged robot with a short torso).

Tolerances: 1e-9 (scaled by max(1, |reference|)) for the exact implementations.  MuJoCo
cannot have massless feet: its swing foot is a point-like body of mass m_f at most
``L = 2 (l_thigh + l_shank) + max(toe, heel) + thickness + ankle_height`` from the stance
ankle; its contribution to M is m_f J_fᵀ J_f with |J_f| <= L, i.e. at most m_f L² per entry,
and to h at most m_f L (g + L ψ̇²) with |ψ̇| <= 3 max|q̇| (an absolute link rate is a sum of
at most three joint rates).  The MuJoCo adapter uses m_f = 1e-6 kg and these bounds (+1e-9)
as its tolerances; the residual shrinks in proportion to m_f (checked).
"""

from __future__ import annotations

import numpy as np
import pytest

import oracle
from gbmpc.model import Biped, BipedParams

MODES = ("L", "R")
C = oracle.MIRROR_C
N_STATES = 12
EXACT_TOL = 1e-9


def _close(got, want, tol):
    """|got - want| <= tol * max(1, |want|_inf), elementwise on the arrays."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    scale = max(1.0, float(np.abs(want).max()))
    err = float(np.abs(got - want).max())
    assert err <= tol * scale, f"error {err:.3e} > {tol:.1e} * {scale:.3g}"


@pytest.fixture(scope="module", params=sorted(oracle.PARAMS))
def params(request) -> BipedParams:
    return oracle.PARAMS[request.param]


_IMPLS: dict = {}  # one adapter per (implementation, parameter set), built on first use


def _states(seed, k=N_STATES):
    return oracle.random_states(seed, k)


# ----------------------------------------------------------------------------- adapters
class Adapter:
    """The interface every implementation provides (one instance per parameter set)."""

    name = "abstract"

    def __init__(self, params: BipedParams):
        self.params = params

    def mass_matrix(self, q, mode):  # (5, 5)
        raise NotImplementedError

    def bias(self, q, qd, mode):  # (5,)
        raise NotImplementedError

    def tolerance_M(self, q, qd, scale):
        """Absolute tolerance on M at (q, q̇) for a reference of size ``scale``."""
        return EXACT_TOL * max(1.0, scale)

    def tolerance_h(self, q, qd, scale):
        """Absolute tolerance on h at (q, q̇) for a reference of size ``scale``."""
        return EXACT_TOL * max(1.0, scale)


class IDAdapter(Adapter):
    def inverse_dynamics(self, q, qd, v, mode):  # u (6,), swing ankle torque 0
        raise NotImplementedError


class ImpactAdapter(IDAdapter):
    def impact(self, q, qd_minus, kind):
        """(q̇⁺ (5,), Λ (2,), velocity of the lifting (old stance) ankle after (2,))."""
        raise NotImplementedError


class PinocchioAdapter(ImpactAdapter):
    name = "pinocchio"

    def __init__(self, params):
        super().__init__(params)
        self.biped = Biped(params)

    def mass_matrix(self, q, mode):
        return self.biped.mass_matrix(q, mode)

    def bias(self, q, qd, mode):
        return self.biped.bias(q, qd, mode)

    def inverse_dynamics(self, q, qd, v, mode):
        return self.biped.inverse_dynamics(q, qd, v, mode)

    def impact(self, q, qd_minus, kind):
        r = self.biped.impact(q, qd_minus, kind)
        return r.qd_plus, r.impulse, r.lifting_ankle_velocity


class KernelAdapter(IDAdapter):
    """The generated closed-form kernel, through the batched methods that call it."""

    name = "kernel"

    def __init__(self, params):
        super().__init__(params)
        self.biped = Biped(params)

    def mass_matrix(self, q, mode):
        return self.biped.mass_matrix_batch(np.atleast_2d(q), mode)[0]

    def bias(self, q, qd, mode):
        return self.biped.bias_batch(np.atleast_2d(q), np.atleast_2d(qd), mode)[0]

    def inverse_dynamics(self, q, qd, v, mode):
        return self.biped.inverse_dynamics_batch(
            np.atleast_2d(q), np.atleast_2d(qd), np.atleast_2d(v), mode
        )[0]


class CasadiAdapter(ImpactAdapter):
    """The NMPC's CasADi model (mode L; mode R by the mirror C, as the NMPC uses it).

    M and h are read off its inverse dynamics ``inv_dyn(q, q̇, q̈) = M q̈ + h``: h at q̈ = 0
    and the columns of M from unit q̈.  The impact solves its (linear in v) residual
    ``S_rᵀ D_e (S_r v - S_l q̇⁻) = 0`` for v = q̇⁺.
    """

    name = "casadi"

    def __init__(self, params):
        super().__init__(params)
        from gbmpc.baselines.nmpc import symbolic_model

        self.biped = Biped(params)
        self.sm = symbolic_model(self.biped)
        self.B_L = np.asarray(self.sm.B, float)
        self.u_index_L = self.biped.input_indices("L")

    def _to_L(self, mode, *xs):
        return [np.asarray(x, float) if mode == "L" else C @ np.asarray(x, float) for x in xs]

    def _gen_force_L(self, q, qd, qdd):
        return np.array(self.sm.inv_dyn(q, qd, qdd)).ravel()

    def mass_matrix(self, q, mode):
        (qL,) = self._to_L(mode, q)
        h0 = self._gen_force_L(qL, np.zeros(5), np.zeros(5))
        M = np.column_stack([self._gen_force_L(qL, np.zeros(5), e) - h0 for e in np.eye(5)])
        return M if mode == "L" else C @ M @ C

    def bias(self, q, qd, mode):
        qL, qdL = self._to_L(mode, q, qd)
        h = self._gen_force_L(qL, qdL, np.zeros(5))
        return h if mode == "L" else C @ h

    def inverse_dynamics(self, q, qd, v, mode):
        qL, qdL, vL = self._to_L(mode, q, qd, v)
        uI = np.linalg.solve(self.B_L, self._gen_force_L(qL, qdL, vL))
        u = np.zeros(6)
        u[self.u_index_L] = uI
        if mode == "R":  # mirror of the 6-vector: swap left and right in each pair
            u = u[[1, 0, 3, 2, 5, 4]]
        return u

    def impact(self, q, qd_minus, kind):
        mode = kind[0]
        qL, qdL = self._to_L(mode, q, qd_minus)

        def res(v):
            return np.array(self.sm.impact(qL, qdL, v)[0]).ravel()

        r0 = res(np.zeros(5))
        A = np.column_stack([res(e) - r0 for e in np.eye(5)])
        v = np.linalg.solve(A, -r0)
        _, lam, lift = (np.array(a).ravel() for a in self.sm.impact(qL, qdL, v))
        if mode == "R":  # mirrored back: joint velocities by C, world x, y unchanged
            v = C @ v
        return v, lam, lift


class MujocoAdapter(Adapter):
    """MuJoCo's fixed-stance model (``mj_fullM``, ``qfrc_bias``) mapped to our coordinates."""

    name = "mujoco"
    foot_mass = 1e-6

    def __init__(self, params, foot_mass=None):
        super().__init__(params)
        import mujoco

        from gbmpc.validate.mujoco_check import FOOT_THICKNESS, compare_dynamics, mjcf

        if foot_mass is not None:
            self.foot_mass = foot_mass
        self.biped = Biped(params)
        self._compare = compare_dynamics
        self._models = {
            m: mujoco.MjModel.from_xml_string(mjcf(params, m, True, foot_mass=self.foot_mass))
            for m in MODES
        }
        p = params
        self.L = (
            2 * (p.l_thigh + p.l_shank)
            + max(p.foot_toe, p.foot_heel)
            + FOOT_THICKNESS
            + p.ankle_height
        )
        self._cache = {}

    def _check(self, q, qd, mode):
        key = (np.asarray(q, float).tobytes(), np.asarray(qd, float).tobytes(), mode)
        if key not in self._cache:
            # compare_dynamics also reports max|Δh| / max|h|, 0/0 when h = 0 (at rest upright)
            with np.errstate(invalid="ignore"):
                self._cache[key] = self._compare(
                    self.biped, q, qd, mode, foot_mass=self.foot_mass, model=self._models[mode]
                )
        return self._cache[key]

    def mass_matrix(self, q, mode):
        return self._check(q, np.zeros(5), mode).M_mujoco

    def bias(self, q, qd, mode):
        return self._check(q, qd, mode).h_mujoco

    def tolerance_M(self, q, qd, scale):
        return self.foot_mass * self.L**2 + super().tolerance_M(q, qd, scale)

    def tolerance_h(self, q, qd, scale):
        rate = 3.0 * float(np.abs(qd).max())
        g = self.params.gravity
        bound = self.foot_mass * self.L * (g + self.L * rate**2)
        return bound + super().tolerance_h(q, qd, scale)


# ----------------------------------------------------------------------------- the tests
class MassBiasTests:
    """M and h of mode L and R against the oracle, and M's own structure."""

    ADAPTER: type[Adapter]

    @pytest.fixture
    def impl(self, params):
        key = (self.ADAPTER, id(params))
        if key not in _IMPLS:
            _IMPLS[key] = self.ADAPTER(params)
        return _IMPLS[key]

    @pytest.mark.parametrize("mode", MODES)
    def test_mass_matrix_matches_the_oracle(self, impl, mode):
        q, _ = _states(101 if mode == "L" else 102)
        for x in q:
            M_ref, _ = oracle.dynamics(impl.params, x, np.zeros(5), mode)
            M = impl.mass_matrix(x, mode)
            tol = impl.tolerance_M(x, np.zeros(5), np.abs(M_ref).max())
            assert np.abs(M - M_ref).max() <= tol, impl.name
            np.testing.assert_allclose(M, M.T, atol=1e-12)
            assert np.linalg.eigvalsh(M).min() > 0.0

    @pytest.mark.parametrize("mode", MODES)
    def test_bias_matches_the_oracle(self, impl, mode):
        q, qd = _states(103 if mode == "L" else 104)
        for x, y in zip(q, qd, strict=True):
            _, h_ref = oracle.dynamics(impl.params, x, y, mode)
            tol = impl.tolerance_h(x, y, np.abs(h_ref).max())
            assert np.abs(impl.bias(x, y, mode) - h_ref).max() <= tol, impl.name

    def test_mirror_relation(self, impl):
        """M_R(Cq) = C M_L(q) C and h_R(Cq, Cq̇) = C h_L(q, q̇) (left-right symmetry)."""
        q, qd = _states(105)
        for x, y in zip(q, qd, strict=True):
            M_L, h_L = impl.mass_matrix(x, "L"), impl.bias(x, y, "L")
            tol_M = 2 * impl.tolerance_M(x, y, np.abs(M_L).max())
            tol_h = 2 * impl.tolerance_h(x, y, np.abs(h_L).max())
            dM = impl.mass_matrix(C @ x, "R") - C @ M_L @ C
            dh = impl.bias(C @ x, C @ y, "R") - C @ h_L
            assert np.abs(dM).max() <= tol_M and np.abs(dh).max() <= tol_h

    def test_upright_and_still_by_hand(self, impl):
        """Standing straight and still: no gravity torque on any joint; the swing shank's
        own entry is I_shank + m_shank (c l_shank)²."""
        p = impl.params
        for mode in MODES:
            h = impl.bias(np.zeros(5), np.zeros(5), mode)
            assert np.abs(h).max() <= impl.tolerance_h(np.zeros(5), np.zeros(5), 0.0)
            M = impl.mass_matrix(np.zeros(5), mode)
            I_s = p.I_shank if p.I_shank is not None else p.m_shank * p.l_shank**2 / 12
            k = 4 if mode == "L" else 3  # swing knee
            want = I_s + p.m_shank * (p.c_shank * p.l_shank) ** 2
            assert abs(M[k, k] - want) <= impl.tolerance_M(np.zeros(5), np.zeros(5), want)


class InverseDynamicsTests:
    """u = ID(q, q̇, v) against the oracle's, and B u = M v + h with B from the power."""

    @pytest.mark.parametrize("mode", MODES)
    def test_inverse_dynamics_matches_the_oracle(self, impl, mode):
        q, qd = _states(111 if mode == "L" else 112)
        v = np.random.default_rng(113).normal(0.0, 5.0, q.shape)
        B = oracle.input_matrix(mode)
        for x, y, a in zip(q, qd, v, strict=True):
            u = impl.inverse_dynamics(x, y, a, mode)
            assert u.shape == (6,) and u[oracle.swing_ankle_index(mode)] == 0.0
            _close(u, oracle.inverse_dynamics(impl.params, x, y, a, mode), EXACT_TOL)
            M, h = oracle.dynamics(impl.params, x, y, mode)
            _close(B @ u, M @ a + h, EXACT_TOL)

    def test_static_hold_is_gravity_compensation(self, impl):
        """q̇ = v = 0: the torques are the gravity torques (the oracle's potential gradient)."""
        q, _ = _states(114)
        p = impl.params
        for x in q:
            for mode in MODES:
                u = impl.inverse_dynamics(x, np.zeros(5), np.zeros(5), mode)
                # dV/dq by central differences of the potential Σ m g y_c (oracle geometry)
                eps = 1e-6
                grad = np.zeros(5)
                for j in range(5):
                    dq = np.zeros(5)
                    dq[j] = eps
                    grad[j] = (_potential(p, x + dq, mode) - _potential(p, x - dq, mode)) / (
                        2 * eps
                    )
                _close(oracle.input_matrix(mode) @ u, grad, 1e-6)


def _potential(p, q, mode):
    total = 0.0
    for m, _, segments, _ in oracle.bodies(p, mode):
        c, _, _ = oracle.point_kinematics(segments, q, np.zeros(5))
        total += m * p.gravity * c[1]
    return total


class ImpactTests:
    """The strike of the swing foot: oracle, zero landing velocity, momentum, mirror, energy."""

    @pytest.mark.parametrize("kind", ["LR", "RL"])
    def test_impact_matches_the_oracle(self, impl, kind):
        q, qd = _states(121 if kind == "LR" else 122)
        for x, y in zip(q, qd, strict=True):
            qd_plus, lam, lift = impl.impact(x, y, kind)
            ref_plus, ref_lam, ref_qe = oracle.impact(impl.params, x, y, kind)
            _close(qd_plus, ref_plus, EXACT_TOL)
            _close(lam, ref_lam, EXACT_TOL)
            _close(lift, ref_qe[5:], EXACT_TOL)

    @pytest.mark.parametrize("kind", ["LR", "RL"])
    def test_landing_ankle_stops_and_momentum_about_it_is_kept(self, impl, kind):
        p = impl.params
        q, qd = _states(123 if kind == "LR" else 124)
        for x, y in zip(q, qd, strict=True):
            qd_plus, _, lift = impl.impact(x, y, kind)
            qe_minus = np.r_[y, 0.0, 0.0]  # the old stance ankle is at rest before
            qe_plus = np.r_[qd_plus, lift]
            # hand-written kinematics: the landing ankle does not move after the strike
            v_land = oracle.landing_ankle_velocity(p, x, qe_plus, kind)
            _close(v_land, np.zeros(2), EXACT_TOL * max(1.0, np.abs(y).max()))
            # the ground impulse acts at the landing ankle: no moment about it
            L0 = oracle.angular_momentum_about_landing_ankle(p, x, qe_minus, kind)
            L1 = oracle.angular_momentum_about_landing_ankle(p, x, qe_plus, kind)
            assert abs(L1 - L0) <= EXACT_TOL * max(1.0, abs(L0))
            # perfectly inelastic: kinetic energy (floating model) does not increase
            D = oracle.floating_mass_matrix(p, x, kind[0])
            assert qe_plus @ D @ qe_plus <= qe_minus @ D @ qe_minus + 1e-9

    def test_mirror_relation_of_the_impact_maps(self, impl):
        """H_RL(Cq) = C H_LR(q) C, with H read column by column (the map is linear in q̇⁻)."""
        q, _ = _states(125, 6)
        for x in q:
            H_LR = np.column_stack([impl.impact(x, e, "LR")[0] for e in np.eye(5)])
            H_RL = np.column_stack([impl.impact(C @ x, e, "RL")[0] for e in np.eye(5)])
            _close(H_RL, C @ H_LR @ C, EXACT_TOL)
            # linearity: the map of a combination is the combination of the maps
            y = np.arange(1.0, 6.0)
            _close(impl.impact(x, y, "LR")[0], H_LR @ y, EXACT_TOL)


# ----------------------------------------------------------------------------- one per impl
class TestPinocchio(MassBiasTests, InverseDynamicsTests, ImpactTests):
    ADAPTER = PinocchioAdapter


class TestKernel(MassBiasTests, InverseDynamicsTests):
    ADAPTER = KernelAdapter


class TestCasadi(MassBiasTests, InverseDynamicsTests, ImpactTests):
    ADAPTER = CasadiAdapter


class TestMujoco(MassBiasTests):
    ADAPTER = MujocoAdapter

    def test_residual_is_the_foot_mass(self, params):
        """The MuJoCo residual shrinks in proportion to the foot mass (its only difference)."""
        q, qd = _states(131, 4)
        errs = []
        for m_f in (1e-4, 1e-6):
            a = MujocoAdapter(params, foot_mass=m_f)
            errs.append(
                max(
                    np.abs(a.mass_matrix(x, "L") - oracle.dynamics(params, x, y, "L")[0]).max()
                    for x, y in zip(q, qd, strict=True)
                )
            )
        assert errs[0] > 1e-9  # the heavier foot is visible ...
        assert errs[1] <= errs[0] / 100 * 1.5 + 1e-12  # ... and 100x lighter is ~100x smaller
