"""Scenes: built-ins load into complete scenes; the CLI lists them."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from teleresync.errors import UnknownNameError
from teleresync.scenes import builtin_scenes, load_scene


def test_builtin_names():
    assert "pick_place" in builtin_scenes()


def test_unknown_builtin_lists_names():
    with pytest.raises(UnknownNameError, match="pick_place"):
        load_scene("no_such_scene")


def test_pick_place_is_complete():
    s = load_scene("pick_place")
    assert s.robot.name == "ur10" and s.robot.tcp_frame == "tool0"
    assert [w.name for w in s.waypoints] == ["home", "pre_grasp", "grasp", "lift", "pre_place", "place"]
    assert len(s.cameras) == 3 and s.active_camera in s.cameras
    assert s.device.name == "phantom_omni"
    names = {o.name for o in s.obstacles}
    assert {"floor", "desk_a_top", "desk_b_top", "block"} <= names
    for w in s.waypoints:
        assert w.q is not None and w.q.shape == (s.robot.model.nq,)
    assert isinstance(s.cameras["front"].T_w_cam, pin.SE3)
    assert np.isclose(s.translation_scale, 4.0)
