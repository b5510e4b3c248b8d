"""Inverse kinematics for the TCP: damped least squares on the ``pin.log6`` pose error.

* :func:`solve_ik` solves a TCP pose with joint limits, seeded random restarts and a collision
  check; it returns the collision-free solution nearest to a reference configuration or raises
  ``PlanningError``.
* :func:`ik_step` is the cheap per-tick version for the simulation loop: a few DLS iterations from
  the current configuration, no restarts; a non-finite input or result leaves ``q`` unchanged and
  reports failure (it never raises on numerical trouble).

The pose error is expressed in the TCP frame (``LOCAL``): ``e = log6(T_w_tcp(q)^-1 * T_w_target)``,
and the Jacobian is ``Jlog6(e) @ J_local``. Joint limits are enforced by clipping after each step.
"""

from __future__ import annotations

import logging
from typing import NamedTuple, Optional

import numpy as np
import pinocchio as pin

from teleresync import _checks
from teleresync.errors import InputError, PlanningError
from teleresync.scenes.model import Robot

log = logging.getLogger(__name__)

_DATA_CACHE: dict[int, tuple[pin.Model, pin.Data]] = {}


def _data_for(model: pin.Model) -> pin.Data:
    """A Data object reused across ``ik_step`` calls for the same model (no per-tick allocation)."""
    entry = _DATA_CACHE.get(id(model))
    if entry is None or entry[0] is not model:
        entry = (model, model.createData())
        _DATA_CACHE[id(model)] = entry
    return entry[1]


class IKStepResult(NamedTuple):
    """Result of :func:`ik_step`.

    Attributes:
        q: (nq,) next configuration [rad]; the input ``q`` unchanged when ``ok`` is False.
        ok: False on a numerical fault (non-finite input, target or result).
        position_error: TCP position error after the step [m] (nan on a fault).
        rotation_error: TCP rotation error after the step [rad] (nan on a fault).
    """

    q: np.ndarray
    ok: bool
    position_error: float
    rotation_error: float


def _pose_error(model: pin.Model, data: pin.Data, q: np.ndarray, fid: int, T_target: pin.SE3) -> tuple[pin.SE3, np.ndarray]:
    pin.framesForwardKinematics(model, data, q)
    T_err = data.oMf[fid].actInv(T_target)
    return T_err, pin.log6(T_err).vector


def _dls_step(model, data, q, fid, T_err, err, damping, max_dq):
    J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
    J = pin.Jlog6(T_err) @ J
    JJt = J @ J.T
    JJt[np.diag_indices_from(JJt)] += damping**2
    dq = J.T @ np.linalg.solve(JJt, err)
    peak = np.max(np.abs(dq))
    if peak > max_dq:
        dq *= max_dq / peak
    return dq


def ik_step(
    robot: Robot,
    q: np.ndarray,
    T_w_tcp_target: pin.SE3,
    *,
    iterations: int = 1,
    damping: float = 1e-3,
    max_dq: float = 0.2,
    data: Optional[pin.Data] = None,
) -> IKStepResult:
    """A few damped-least-squares IK iterations towards a TCP target, for a control loop.

    Args:
        robot: the robot (its ``model``, ``tcp_frame_id`` and joint limits are used).
        q: (nq,) current configuration [rad].
        T_w_tcp_target: commanded TCP pose in the world frame.
        iterations: DLS iterations this call (>= 1).
        damping: DLS damping lambda [-] (on a twist error mixing m and rad).
        max_dq: largest joint change per iteration [rad]; larger steps are scaled down.
        data: optional Pinocchio data to use (else a per-model cached one).

    Returns:
        :class:`IKStepResult`. Never raises on numerical trouble: on a non-finite ``q``,
        target or result, returns the input ``q`` (copied) with ``ok=False``.
    """
    model = robot.model
    data = _data_for(model) if data is None else data
    q_in = np.asarray(q, dtype=float)
    fault = IKStepResult(q_in.copy(), False, float("nan"), float("nan"))
    try:
        if q_in.shape != (model.nq,) or not np.all(np.isfinite(q_in)):
            return fault
        M = T_w_tcp_target.homogeneous
        if not np.all(np.isfinite(M)):
            return fault
        fid = robot.tcp_frame_id
        qk = q_in.copy()
        T_err, err = _pose_error(model, data, qk, fid, T_w_tcp_target)
        for _ in range(max(1, int(iterations))):
            dq = _dls_step(model, data, qk, fid, T_err, err, damping, max_dq)
            qk = np.clip(pin.integrate(model, qk, dq), robot.q_lo, robot.q_hi)
            T_err, err = _pose_error(model, data, qk, fid, T_w_tcp_target)
        if not (np.all(np.isfinite(qk)) and np.all(np.isfinite(err))):
            return fault
        return IKStepResult(qk, True, float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:])))
    except (np.linalg.LinAlgError, ValueError, RuntimeError, FloatingPointError):
        return fault


def _converge(robot, data, q, T_target, tol_pos, tol_rot, max_iters, damping):
    model, fid = robot.model, robot.tcp_frame_id
    T_err, err = _pose_error(model, data, q, fid, T_target)
    for _ in range(max_iters):
        if np.linalg.norm(err[:3]) <= tol_pos and np.linalg.norm(err[3:]) <= tol_rot:
            return q, True
        dq = _dls_step(model, data, q, fid, T_err, err, damping, 0.5)
        q = np.clip(pin.integrate(model, q, dq), robot.q_lo, robot.q_hi)
        T_err, err = _pose_error(model, data, q, fid, T_target)
        if not np.all(np.isfinite(q)):
            return q, False
    return q, bool(np.linalg.norm(err[:3]) <= tol_pos and np.linalg.norm(err[3:]) <= tol_rot)


def solve_ik(
    robot: Robot,
    T_w_tcp: pin.SE3,
    *,
    q0: Optional[np.ndarray] = None,
    world=None,
    seed: int = 0,
    restarts: int = 30,
    n_candidates: int = 1,
    q_ref: Optional[np.ndarray] = None,
    tol_pos: float = 1e-4,
    tol_rot: float = 1e-3,
    max_iters: int = 150,
    damping: float = 1e-4,
    what: str = "target",
) -> np.ndarray:
    """Solve a TCP pose: a configuration with ``FK(q) == T_w_tcp`` inside the joint limits.

    Tries ``q0`` first (default ``robot.q_home``), then up to ``restarts`` configurations drawn
    uniformly inside the joint limits from ``np.random.default_rng(seed)``. Stops after
    ``n_candidates`` valid solutions and returns the one nearest (joint-space distance) to
    ``q_ref`` (default ``q0``).

    Args:
        robot: the robot.
        T_w_tcp: target TCP pose in the world frame.
        q0: (nq,) first initial guess [rad].
        world: a :class:`~teleresync.planner.collision.CollisionWorld`; if given, solutions in
            collision are rejected.
        seed: seed of the restart generator.
        restarts: number of random restarts (>= 0).
        n_candidates: valid solutions to collect before choosing the nearest (>= 1).
        q_ref: (nq,) reference for "nearest" [rad].
        tol_pos: position tolerance [m]; tol_rot: rotation tolerance [rad].
        max_iters: DLS iterations per attempt.
        damping: DLS damping [-].
        what: name used in error messages (e.g. the waypoint name).

    Returns:
        (nq,) joint configuration [rad].

    Raises:
        InputError: malformed arguments.
        PlanningError: no collision-free solution within the limits was found.
    """
    T_w_tcp = _checks.se3(T_w_tcp, "T_w_tcp")
    model = robot.model
    q0 = robot.q_home.copy() if q0 is None else _checks.finite_array(q0, "q0", (model.nq,)).copy()
    q_ref = q0 if q_ref is None else _checks.finite_array(q_ref, "q_ref", (model.nq,))
    _checks.positive(tol_pos, "tol_pos")
    _checks.positive(tol_rot, "tol_rot")
    if int(restarts) < 0:
        raise InputError(f"restarts: got {restarts!r}; allowed: an integer >= 0")
    if int(n_candidates) < 1:
        raise InputError(f"n_candidates: got {n_candidates!r}; allowed: an integer >= 1")
    rng = np.random.default_rng(seed)
    data = model.createData()
    found: list[np.ndarray] = []
    n_converged = 0
    n_colliding = 0
    starts = [np.clip(q0, robot.q_lo, robot.q_hi)]
    for attempt in range(int(restarts) + 1):
        q_init = starts[0] if attempt == 0 else rng.uniform(robot.q_lo, robot.q_hi)
        q, ok = _converge(robot, data, q_init, T_w_tcp, tol_pos, tol_rot, max_iters, damping)
        if not ok:
            continue
        n_converged += 1
        if world is not None and world.in_collision(q):
            n_colliding += 1
            continue
        found.append(q.copy())
        if len(found) >= n_candidates:
            break
    if not found:
        p = np.array2string(T_w_tcp.translation, precision=3)
        if n_converged:
            raise PlanningError(
                f"IK for {what}: all {n_converged} solutions reaching TCP position {p} m are in collision "
                f"({restarts + 1} attempts, seed {seed})"
            )
        raise PlanningError(
            f"IK for {what}: no solution within the joint limits reaches TCP position {p} m "
            f"(tolerance {tol_pos:g} m / {tol_rot:g} rad, {restarts + 1} attempts, seed {seed})"
        )
    dists = [np.linalg.norm(pin.difference(model, q_ref, q)) for q in found]
    return found[int(np.argmin(dists))]
