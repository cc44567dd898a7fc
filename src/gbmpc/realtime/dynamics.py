"""Stance dynamics for the 1 kHz path: the one inverse-dynamics implementation and the
contact wrench it implies.

In stance mode I the robot is a fixed-base tree rooted at the stance ankle.  For a commanded
acceleration ``v`` (5,) at the measured ``(q, q̇)``:

* inverse dynamics (eq. 5): ``u_I = B_I⁻¹ (M_I(q) v + h_I(q, q̇))``, returned as the full
  6-vector ``u`` with the swing-ankle torque 0 (massless swing foot);
* the stance-foot force ``F = m (a_com − g)``, ``N = F_y``;
* the stance-ankle moment ``m_a = τ_ankle + a F_x`` (``a`` the ankle height) and the centre of
  pressure ``d = −m_a / N`` forward of the ankle.

All three come from one compiled Newton–Euler pass (:func:`gbmpc.realtime._stance.stance_input`,
~1 µs; a test holds it to Pinocchio's RNEA and centre of mass at 1e-12), with the swing
ankle's height over the stance ankle and its rate (:attr:`StanceDynamics.swing_height`,
:attr:`StanceDynamics.swing_rate`: the landing torque's touchdown prediction).  All three are affine
in ``v``: ``u(v + δ) = u(v) + P_id M_pin T δ`` and ``a_com(v + δ) = a_com(v) + J_com T δ``;
:meth:`StanceDynamics.wrench_map` returns the rows ``(F_x, N, m_a)`` of that map from
Pinocchio's CRBA and centre-of-mass Jacobian (used by the contact QP, on the ticks where a
limit is hit).

The reference of the controller is kept in Pinocchio's coordinates of the mode
(``q_pin = T q``, :meth:`StanceDynamics.to_pin`), the input of
:meth:`StanceDynamics.inverse_dynamics_pin`.  Each instance owns its Pinocchio ``Data``
(Model/Data split) and its buffers: nothing is validated or allocated per call apart from
Pinocchio's own return arrays in :meth:`~StanceDynamics.wrench_map`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from gbmpc.model import MODES, Biped
from gbmpc.model.kernels import param_vector
from gbmpc.realtime._stance import rows_times, stance_input

__all__ = ["StanceDynamics"]


class _Mode:
    __slots__ = ("model", "data", "T", "TT", "Tinv", "P_id", "P", "ankle", "left")

    def __init__(self, biped: Biped, mode: str) -> None:
        mm = biped.stance_model(mode)
        self.model = mm.model
        self.data = mm.model.createData()
        self.T = np.ascontiguousarray(mm.T)
        self.TT = np.ascontiguousarray(mm.T.T)
        self.Tinv = np.ascontiguousarray(np.linalg.inv(mm.T))  # v = T⁻¹ v_pin
        self.P_id = np.ascontiguousarray(mm.P_id)  # (6, 5): u = P_id τ_pin
        # u = P Q for the generalised force Q = M_I v + h_I of the paper's q (τ_pin = T⁻ᵀ Q)
        self.P = np.ascontiguousarray(mm.P_id @ self.Tinv.T)
        self.left = mode == "L"
        self.ankle = int(mm.u_index[4])  # index of the stance-ankle torque in u


class StanceDynamics:
    """Inverse dynamics and contact wrench of the stance modes of one :class:`Biped`.

    Parameters
    ----------
    biped : Biped
        The controller's model.

    Notes
    -----
    Methods take ``mode`` ("L" or "R") and float (5,) arrays and do not validate them.
    Results go to internal buffers (``u``, ``wrench``) that the next call overwrites.
    """

    def __init__(self, biped: Biped) -> None:
        if not isinstance(biped, Biped):
            raise ValueError(f"biped must be a Biped, got {type(biped).__name__}")
        self.biped = biped
        p = biped.params
        self.mass = float(biped.total_mass)
        self.gravity = float(p.gravity)
        self.ankle_height = float(p.ankle_height)
        self._m = {md: _Mode(biped, md) for md in MODES}
        self._p = np.array(param_vector(p), dtype=float)  # the kernel's robot parameters
        self._eye = np.eye(5)
        self._qp = np.zeros(5)  # T q of the last inverse dynamics (the QP's configuration)
        self._x = np.zeros(10)
        self._v = np.zeros(5)
        #: the commanded acceleration in Pinocchio coordinates (T v), input of
        #: :meth:`inverse_dynamics_pin`
        self.v_pin = np.zeros(5)
        self.u = np.zeros(6)
        #: (F_x [N], N [N], m_a [N m]) of the last inverse dynamics (either entry point)
        self.wrench = np.zeros(3)
        #: the same three as Python floats (the per-tick contact test reads these)
        self.fx = self.fn = self.ma = 0.0
        #: the swing ankle's height over the stance ankle [m] and its rate [m/s] at the state
        #: of the last inverse dynamics (0 at a touchdown on level ground)
        self.swing_height = self.swing_rate = 0.0
        self._G = np.zeros((3, 5))
        self._MT = np.zeros((5, 5))
        self._M = np.zeros((5, 5))
        self._lower = np.tril(np.ones((5, 5), dtype=bool), -1)
        self._tau = np.zeros(5)
        self._du = np.zeros(6)
        # compile the kernels now (once per process), never inside the control loop
        self.inverse_dynamics("L", self._v, self._v, self._v)
        self.rows_to_pin("L", self._G[:2], self._MT[:2])

    def inverse_dynamics(self, mode: str, q, qd, v, wrench: bool = False) -> np.ndarray:
        """u (6,) [N m] giving q̈ = v at (q, q̇) in ``mode`` (eq. 5); also the wrench.

        Fills :attr:`wrench` = (F_x, N, m_a) of that motion (and :attr:`fx`, :attr:`fn`,
        :attr:`ma`) whatever ``wrench`` says (it costs nothing extra; the argument is kept for
        the callers that state what they read).
        """
        x = self._x
        x[:5] = q
        x[5:] = qd
        self._v[:] = v
        return self._solve(self._m[mode], x, self._v, self._eye)

    def inverse_dynamics_pin(self, mode: str, x: np.ndarray, wrench: bool = False) -> np.ndarray:
        """u (6,) [N m] for the state ``x`` (10,) and the acceleration in :attr:`v_pin`.

        The same inverse dynamics as :meth:`inverse_dynamics` with ``v`` given as ``T v``
        (Pinocchio coordinates of ``mode``, see :meth:`to_pin`): the per-tick path of the
        controller, whose reference is stored in those coordinates.
        """
        md = self._m[mode]
        self._x[:] = x  # a contiguous float copy: one compiled signature whatever the plant
        return self._solve(md, self._x, self.v_pin, md.Tinv)

    def _solve(self, md: _Mode, x: np.ndarray, v: np.ndarray, V: np.ndarray) -> np.ndarray:
        self.fx, self.fn, self.ma, self.swing_height, self.swing_rate = stance_input(
            self._p, x, v, V, md.P, md.T, md.ankle, self.ankle_height, md.left, self.u,
            self.wrench, self._qp,
        )  # fmt: skip
        return self.u

    def to_pin(self, mode: str, rows: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Rows of accelerations (k, 5) in Pinocchio coordinates (``rows Tᵀ``) into ``out``."""
        return np.dot(rows, self._m[mode].TT, out=out)

    def rows_to_pin(self, mode: str, rows: np.ndarray, out: np.ndarray) -> np.ndarray:
        """:meth:`to_pin` of C-contiguous float rows (k, 5) into ``out`` (k, 5), compiled.

        No BLAS call (:func:`~gbmpc.realtime._stance.rows_times`): the path of the ticks that
        start a segment, where the code is cold and ``np.dot`` costs several µs.
        """
        rows_times(rows, self._m[mode].TT, out)
        return out

    def wrench_map(self, mode: str, q=None) -> np.ndarray:
        """Rows G (3, 5) with d(F_x, N, m_a) = G δ for a change δ of the acceleration.

        At the configuration ``q`` (default: that of the last inverse dynamics); costs one
        CRBA and one CoM Jacobian.
        """
        md = self._m[mode]
        if q is not None:
            np.dot(md.T, q, out=self._qp)
        Mu = pin.crba(md.model, md.data, self._qp)  # upper triangle filled
        M = self._M
        np.copyto(M, Mu)
        np.copyto(M, Mu.T, where=self._lower)
        Jc = pin.jacobianCenterOfMass(md.model, md.data, self._qp, False)
        G = self._G
        np.dot(Jc[:2], md.T, out=G[:2])
        G[:2] *= self.mass
        np.dot(M, md.T, out=self._MT)
        G[2] = md.P_id[md.ankle] @ self._MT
        G[2] += self.ankle_height * G[0]
        return G

    def shift(self, mode: str, delta) -> np.ndarray:
        """Add ``δ`` to the acceleration of the last inverse dynamics: u ← u + P M T δ.

        Exact (u is affine in the acceleration); needs the :meth:`wrench_map` of the same
        configuration (its ``M T``). Returns :attr:`u`.
        """
        md = self._m[mode]
        np.dot(self._MT, delta, out=self._tau)
        np.dot(md.P_id, self._tau, out=self._du)
        self.u += self._du
        return self.u

    def input_map(self, mode: str, out: np.ndarray) -> np.ndarray:
        """``D = P M T`` (6, 5) into ``out``: ``u(v + δ) = u(v) + D δ`` (see :meth:`shift`).

        Needs the :meth:`wrench_map` of the same configuration (its ``M T``).
        """
        return np.dot(self._m[mode].P_id, self._MT, out=out)

    def kernel_maps(self, mode: str) -> tuple[np.ndarray, np.ndarray, int]:
        """``(P, T, ankle)`` of ``mode`` for the compiled kernels: ``u = P Q`` (6, 5) for the
        generalised force Q of the paper's q, Pinocchio's coordinates ``T`` (5, 5) and the
        stance-ankle index in u (copies: the caller's own C-contiguous arrays)."""
        md = self._m[mode]
        return md.P.copy(), md.T.copy(), md.ankle

    def ankle_index(self, mode: str) -> int:
        """Index of the stance-ankle torque of ``mode`` in u."""
        return self._m[mode].ankle
