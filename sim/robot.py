"""The simulated robot: joint state that follows the commanded TCP by one DLS IK step per tick.

:class:`RobotFollower` runs the same damped-least-squares step as
:func:`teleresync.planner.ik_step` (pose error ``log6(T_w_tcp(q)^-1 · T_target)`` in the TCP
frame, Jacobian ``Jlog6 · J_local``, joint step scaled to ``max_dq``, clipped to the limits),
fused into one kinematics pass per tick (``computeJointJacobians`` gives FK and the Jacobian
together), which makes it ~4× faster than calling ``ik_step`` (13 µs vs 56 µs here).
The reported tracking error is the error *before* the step.

A non-finite target or result never moves the robot: ``q`` is kept and the step reports
failure (CONVENTIONS: a numerical fault never becomes a motion command).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from teleresync import _checks
from teleresync.scenes.model import Robot

_LOCAL = pin.ReferenceFrame.LOCAL

try:  # numpy's solver kernel without the Python-side checks of np.linalg.solve (1 µs vs 5 µs)
    from numpy.linalg import _umath_linalg as _ul

    def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
        return _ul.solve1(A, b)

except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    _solve = np.linalg.solve


class StepResult(NamedTuple):
    """One IK step: ``ok`` False on a numerical fault; ``position_error`` [m] and
    ``rotation_error`` [rad] before the step; ``at_limit`` True if a joint is clipped at a limit."""

    ok: bool
    position_error: float
    rotation_error: float
    at_limit: bool


class RobotFollower:
    """A robot whose joints follow a commanded TCP pose, one IK step per :meth:`step`.

    Args:
        robot: the scene's robot.
        q0: (nq,) initial configuration [rad].
        damping: DLS damping λ [-]. max_dq: largest joint change per step [rad].
        limit_tol: a joint within this of a limit counts as "at the limit" [rad].
    """

    def __init__(self, robot: Robot, q0: np.ndarray, *, damping: float = 1e-3, max_dq: float = 0.2, limit_tol: float = 1e-9):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.fid = robot.tcp_frame_id
        self.q = _checks.finite_array(q0, "q0", (robot.model.nq,)).copy()
        self._lo = np.asarray(robot.q_lo, dtype=float) + limit_tol
        self._hi = np.asarray(robot.q_hi, dtype=float) - limit_tol
        self._qlo = np.asarray(robot.q_lo, dtype=float)
        self._qhi = np.asarray(robot.q_hi, dtype=float)
        self._damp = _checks.positive(damping, "damping") ** 2 * np.eye(6)
        self.max_dq = _checks.positive(max_dq, "max_dq")
        self._same_space = robot.model.nq == robot.model.nv

    def tcp(self) -> pin.SE3:
        """The TCP pose T_w_tcp at the current joints (a copy)."""
        pin.framesForwardKinematics(self.model, self.data, self.q)
        return self.data.oMf[self.fid].copy()

    def step(self, T_w_target: pin.SE3) -> StepResult:
        """One DLS step towards ``T_w_target`` (pin.SE3, world); updates :attr:`q` unless it faults."""
        m, d, q = self.model, self.data, self.q
        try:
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacement(m, d, self.fid)
            T_err = d.oMf[self.fid].actInv(T_w_target)
            err = pin.log6(T_err).vector
            J = pin.Jlog6(T_err) @ pin.getFrameJacobian(m, d, self.fid, _LOCAL)
            dq = J.T @ _solve(J @ J.T + self._damp, err)
        except (np.linalg.LinAlgError, ValueError, RuntimeError, FloatingPointError):
            return StepResult(False, float("nan"), float("nan"), False)
        peak = float(np.abs(dq).max())
        if not peak < math.inf:  # NaN or infinite: a numerical fault never moves the robot
            return StepResult(False, float("nan"), float("nan"), False)
        if peak > self.max_dq:
            dq *= self.max_dq / peak
        q_new = q + dq if self._same_space else pin.integrate(m, q, dq)
        lo, hi = self._qlo, self._qhi
        at_limit = bool((q_new <= self._lo).any() or (q_new >= self._hi).any())
        if at_limit:
            q_new = np.minimum(np.maximum(q_new, lo), hi)
        self.q = q_new
        e0, e1, e2, e3, e4, e5 = err.tolist()
        return StepResult(True, math.sqrt(e0 * e0 + e1 * e1 + e2 * e2), math.sqrt(e3 * e3 + e4 * e4 + e5 * e5), at_limit)
