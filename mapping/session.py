"""The teleoperation session: one stateful object that runs the paper's Section III loop.

Each call to :meth:`TeleopSession.tick` is one tick of the ~1 kHz haptic loop. While
coupled, the device sample T_h_hip gives the TCP command by Eq. 2 and Eq. 1. While the
clutch is pressed the robot holds. Releasing the clutch re-synchronizes (Eq. 3, Eq. 4)
with the current active camera and scales. Changing the camera or the scales while
coupled is an implicit decouple and re-couple at the last device sample. None of these
events moves the robot: the commanded T_w_tcp is continuous across every one of them.

A numerical fault (a NaN or non-rotation device sample) never becomes a motion command:
the robot holds its last pose, the fault is recorded in :attr:`TeleopSession.events`, and
the next valid sample re-synchronizes (so the hand's motion during the fault does not
make the robot jump).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal, Optional, Union

import numpy as np
import pinocchio as pin

from teleresync import _checks
from teleresync.errors import InputError
from teleresync.mapping.camera import Camera
from teleresync.mapping.scaling import (
    ROTATION_MODES,
    RotationMode,
    _scale_relative_unchecked,
    scale_rotation,
)
from teleresync.mapping.sync import Synchronization, _synchronize_unchecked

log = logging.getLogger(__name__)

EventKind = Literal["couple", "decouple", "camera", "scale", "fault"]
SyncReason = Literal["couple", "camera", "scale", "fault-recovery"]


@dataclass(frozen=True)
class SyncEvent:
    """One synchronization (Eq. 3 + Eq. 4) in the session history.

    Attributes:
        t: session time [s]. camera: active camera name. translation_scale, rotation_scale:
        S_t and S_r in force. T_w_vh, T_vhip_tcp: the transforms set. reason: what caused it.
        T_w_tcp: the TCP pose at that instant (unchanged by the sync).
    """

    t: float
    camera: str
    translation_scale: float
    rotation_scale: float
    T_w_vh: pin.SE3
    T_vhip_tcp: pin.SE3
    T_w_tcp: pin.SE3
    reason: SyncReason


@dataclass(frozen=True)
class SessionEvent:
    """A discrete session event: couple, decouple, camera or scale change, or a fault."""

    t: float
    kind: EventKind
    detail: str = ""


SE3Like = Union[pin.SE3, np.ndarray]


def _sample(T_h_hip: SE3Like) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """(R, p) of a device sample, or None if it is not a finite proper rotation (a fault)."""
    if isinstance(T_h_hip, pin.SE3):
        R, p = T_h_hip.rotation, T_h_hip.translation
    else:
        M = np.asarray(T_h_hip, dtype=float)
        if M.shape != (4, 4):
            return None
        R, p = M[:3, :3], M[:3, 3]
    if not (np.isfinite(R).all() and np.isfinite(p).all()):
        return None
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0.0:
        return None
    return R, p


class TeleopSession:
    """Drives one teleoperation: coupling, clutching, camera and scale changes, Eq. 1–4.

    Args:
        T_w_tcp: the robot's TCP pose in the world at start (pin.SE3, metres).
        cameras: the cameras, as a mapping name → Camera or an iterable of Camera.
        active_camera: name of the camera active at start.
        translation_scale: S_t > 0 [-]. rotation_scale: S_r > 0 [-].
        rotation_mode: "relative" (default, continuous; see ``teleresync.mapping.scaling``)
            or "absolute" (the paper's Eq. 2 verbatim).
        dt: tick period [s] used when :meth:`tick` is not given a time (default 1 ms).

    The session starts decoupled; the first :meth:`tick` with the clutch released, or an
    explicit :meth:`couple`, synchronizes.
    """

    def __init__(
        self,
        T_w_tcp: SE3Like,
        cameras: Union[Mapping[str, Camera], Iterable[Camera]],
        active_camera: str,
        *,
        translation_scale: float = 1.0,
        rotation_scale: float = 1.0,
        rotation_mode: RotationMode = "relative",
        dt: float = 1e-3,
    ) -> None:
        self._T_w_tcp = _checks.se3(T_w_tcp, "T_w_tcp")
        cams = dict(cameras) if isinstance(cameras, Mapping) else {c.name: c for c in cameras}
        if not cams:
            raise InputError("cameras: at least one camera is required, got none")
        for name, cam in cams.items():
            if not isinstance(cam, Camera):
                raise InputError(f"cameras[{name!r}]: expected a teleresync Camera, got {type(cam).__name__}")
        self._cameras: dict[str, Camera] = cams
        self._camera = _checks.one_of(active_camera, "active_camera", cams)
        self._s_t = _checks.positive(translation_scale, "translation_scale")
        self._s_r = _checks.positive(rotation_scale, "rotation_scale")
        self._mode = _checks.one_of(rotation_mode, "rotation_mode", ROTATION_MODES)
        self._dt = _checks.positive(dt, "dt")
        self._t = 0.0
        self._n_ticks = 0
        self._sync: Optional[Synchronization] = None
        self._R_h_hip0 = np.eye(3)
        self._last_sample: Optional[tuple[np.ndarray, np.ndarray]] = None
        self._needs_resync = False
        self.history: list[SyncEvent] = []
        self.events: list[SessionEvent] = []

    # ------------------------------------------------------------------ state
    @property
    def coupled(self) -> bool:
        """True while the robot follows the device."""
        return self._sync is not None

    @property
    def T_w_tcp(self) -> pin.SE3:
        """The last commanded TCP pose in the world (a copy)."""
        return self._T_w_tcp.copy()

    @property
    def sync(self) -> Optional[Synchronization]:
        """The synchronization in force while coupled, else None."""
        return self._sync

    @property
    def last_sync(self) -> Optional[SyncEvent]:
        """The most recent synchronization event, if any."""
        return self.history[-1] if self.history else None

    @property
    def camera(self) -> Camera:
        """The active camera."""
        return self._cameras[self._camera]

    @property
    def cameras(self) -> dict[str, Camera]:
        """All cameras by name (a copy of the mapping)."""
        return dict(self._cameras)

    @property
    def translation_scale(self) -> float:
        return self._s_t

    @property
    def rotation_scale(self) -> float:
        return self._s_r

    @property
    def rotation_mode(self) -> str:
        return self._mode

    @property
    def time(self) -> float:
        """Session time of the last tick or event [s]."""
        return self._t

    @property
    def n_resyncs(self) -> int:
        """Re-synchronizations so far: every synchronization after the first coupling."""
        return max(0, len(self.history) - 1)

    @property
    def avatar_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Not known to the session (needs the device box); see ``scenes.DeviceSpec``."""
        raise AttributeError("avatar_box needs the device workspace; use device.box_lo * translation_scale")

    # ------------------------------------------------------------------ helpers
    def _now(self, t: Optional[float]) -> float:
        if t is not None:
            t = float(t)
            if not np.isfinite(t):
                raise InputError(f"t: session time must be finite, got {t!r}")
            self._t = t
        return self._t

    def _scaled(self, R: np.ndarray, p: np.ndarray) -> pin.SE3:
        if self._mode == "relative":
            return _scale_relative_unchecked(R, p, self._R_h_hip0, self._s_t, self._s_r)
        return pin.SE3(scale_rotation(R, self._s_r), self._s_t * p)

    def _synchronize(self, R: np.ndarray, p: np.ndarray, reason: SyncReason) -> Synchronization:
        self._R_h_hip0 = R.copy()
        T_vh_vhip = self._scaled(R, p)
        sync = _synchronize_unchecked(self._T_w_tcp, T_vh_vhip, self.camera.R_w_cam)
        self._sync = sync
        self._needs_resync = False
        self.history.append(
            SyncEvent(self._t, self._camera, self._s_t, self._s_r, sync.T_w_vh, sync.T_vhip_tcp, self._T_w_tcp.copy(), reason)
        )
        return sync

    # ------------------------------------------------------------------ events
    def couple(self, T_h_hip: SE3Like, t: Optional[float] = None) -> Synchronization:
        """Attach the robot to the device at sample ``T_h_hip`` (Eq. 3, Eq. 4). Robot does not move."""
        s = _sample(T_h_hip)
        if s is None:
            _checks.se3(T_h_hip, "T_h_hip")  # raises the precise InputError
            raise InputError("T_h_hip: not a valid device sample")  # pragma: no cover
        self._now(t)
        self._last_sample = (s[0].copy(), s[1].copy())
        if self._sync is None:
            self.events.append(SessionEvent(self._t, "couple", self._camera))
        return self._synchronize(s[0], s[1], "couple")

    def decouple(self, t: Optional[float] = None) -> None:
        """Detach (clutch pressed): the robot holds its pose whatever the device does."""
        self._now(t)
        if self._sync is not None:
            self._sync = None
            self.events.append(SessionEvent(self._t, "decouple"))

    def set_camera(self, name: str, t: Optional[float] = None) -> None:
        """Make ``name`` the active camera. While coupled: an implicit decouple and re-couple."""
        _checks.one_of(name, "camera", self._cameras)
        self._now(t)
        if name == self._camera:
            return
        self._camera = name
        self.events.append(SessionEvent(self._t, "camera", name))
        if self._sync is not None and self._last_sample is not None:
            self._synchronize(*self._last_sample, "camera")

    def set_scales(
        self, translation_scale: Optional[float] = None, rotation_scale: Optional[float] = None, t: Optional[float] = None
    ) -> None:
        """Change S_t and/or S_r. While coupled: an implicit decouple and re-couple."""
        s_t = self._s_t if translation_scale is None else _checks.positive(translation_scale, "translation_scale")
        s_r = self._s_r if rotation_scale is None else _checks.positive(rotation_scale, "rotation_scale")
        self._now(t)
        if (s_t, s_r) == (self._s_t, self._s_r):
            return
        self._s_t, self._s_r = s_t, s_r
        self.events.append(SessionEvent(self._t, "scale", f"S_t={s_t:g} S_r={s_r:g}"))
        if self._sync is not None and self._last_sample is not None:
            self._synchronize(*self._last_sample, "scale")

    # ------------------------------------------------------------------ the loop
    def tick(self, T_h_hip: SE3Like, clutch: bool = False, t: Optional[float] = None) -> pin.SE3:
        """One haptic-loop tick.

        Args:
            T_h_hip: the device sample, pose of the HIP in ``h`` (pin.SE3 or 4x4), metres.
            clutch: True while the clutch (decouple button) is pressed.
            t: session time [s]; default: previous time + ``dt``.
        Returns:
            The commanded TCP pose T_w_tcp (pin.SE3). It equals the previous command while
            decoupled, on a fault, and at every (re)synchronization.
        """
        if t is None:
            self._t += self._dt
        else:
            self._now(t)
        self._n_ticks += 1
        s = _sample(T_h_hip)
        if s is None:
            self.events.append(SessionEvent(self._t, "fault", "invalid device sample (non-finite or not a rotation)"))
            log.warning("t=%.3f s: invalid device sample; robot holds its pose", self._t)
            if self._sync is not None:
                self._needs_resync = True
            return self._T_w_tcp.copy()
        R, p = s
        if clutch:
            if self._sync is not None:
                self._sync = None
                self.events.append(SessionEvent(self._t, "decouple"))
            self._last_sample = (R, p)
            return self._T_w_tcp.copy()
        if self._sync is None:
            self.events.append(SessionEvent(self._t, "couple", self._camera))
            self._last_sample = (R, p)
            self._synchronize(R, p, "couple")
            return self._T_w_tcp.copy()
        if self._needs_resync:
            self._last_sample = (R, p)
            self._synchronize(R, p, "fault-recovery")
            return self._T_w_tcp.copy()
        self._last_sample = (R, p)
        sync = self._sync
        self._T_w_tcp = sync.T_w_vh * self._scaled(R, p) * sync.T_vhip_tcp
        return self._T_w_tcp.copy()
