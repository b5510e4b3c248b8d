"""Views of teleresync results: the meshcat cell view (live or static HTML), run animations and the paper's figures.

- :func:`build_view` draws cell, path, cover, force field (and a run) into a server-less
  :class:`SceneRecorder`; ``recorder.save_html(...)`` writes a self-contained page and
  :func:`serve` shows it live on 127.0.0.1.
- :mod:`teleresync.viz.figures` draws the Fig. 3–7 analogues and the results chart with matplotlib.
"""

from teleresync.viz.recorder import SceneRecorder, recording_visualizer
from teleresync.viz.scene_view import ViewInfo, set_viewpoint
from teleresync.viz.view import build_view, check_path_for_scene

__all__ = ["SceneRecorder", "ViewInfo", "build_view", "check_path_for_scene", "recording_visualizer", "set_viewpoint"]
