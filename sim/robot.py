"""The simulated robot: joint state that follows the commanded TCP by one DLS IK step per tick.

:class:`RobotFollower` calls :func:`teleresync.planner.ik_step` (the project's one
damped-least-squares step: pose error ``log6(T_w_tcp(q)^-1 · T_target)`` in the TCP frame,
Jacobian ``Jlog6 · J_local``, joint step scaled to ``max_dq``, clipped to the limits) on its
unchecked fast path, with arguments validated once here. The reported tracking error is the
error *after* the step.

A non-finite target or result never moves the robot: ``q`` is kept and the step reports
failure (CONVENTIONS: a numerical fault never becomes a motion command).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from teleresync import _checks
from teleresync.errors import InputError
from teleresync.planner import ik_step
from teleresync.scenes.model import Robot


class StepResult(NamedTuple):
    """One IK step: ``ok`` False on a numerical fault; ``position_error`` [m] and
    ``rotation_error`` [rad] after the step; ``at_limit`` True if a joint is at a limit."""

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
        if not isinstance(robot, Robot):
            raise InputError(f"robot: expected a teleresync Robot, got {type(robot).__name__}")
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.fid = robot.tcp_frame_id
        self.q = _checks.finite_array(q0, "q0", (robot.model.nq,)).astype(float, copy=True)
        self._lo = np.asarray(robot.q_lo, dtype=float) + _checks.positive(limit_tol, "limit_tol", allow_zero=True)
        self._hi = np.asarray(robot.q_hi, dtype=float) - limit_tol
        self.damping = _checks.positive(damping, "damping")
        self.max_dq = _checks.positive(max_dq, "max_dq")

    def tcp(self) -> pin.SE3:
        """The TCP pose T_w_tcp at the current joints (a copy)."""
        pin.framesForwardKinematics(self.model, self.data, self.q)
        return self.data.oMf[self.fid].copy()

    def step(self, T_w_target: pin.SE3) -> StepResult:
        """One DLS step towards ``T_w_target`` (pin.SE3, world); updates :attr:`q` unless it faults."""
        res = ik_step(self.robot, self.q, T_w_target, damping=self.damping, max_dq=self.max_dq, data=self.data, check=False)
        if not res.ok:
            return StepResult(False, res.position_error, res.rotation_error, False)
        q = res.q
        self.q = q
        return StepResult(True, res.position_error, res.rotation_error, bool((q <= self._lo).any() or (q >= self._hi).any()))
