"""Off-screen rendering: videos of recorded runs with the ideal kinematic run drawn beside them.

Physics side: uses :mod:`nh_mujoco.physics` (recorded states, the vehicle state reader) and the
kinematic models; nothing on the kinematic side imports it.
"""

from __future__ import annotations

from nh_mujoco.rendering.gl import BACKENDS, RenderBackendError, make_renderer
from nh_mujoco.rendering.scene import CAMERAS
from nh_mujoco.rendering.video import (
                                       FrameRenderer,
                                       Replay,
                                       VideoOptions,
                                       check_video_path,
                                       load_replay,
                                       n_frames,
                                       render_video,
                                       replay_of,
)

__all__ = ["BACKENDS", "CAMERAS", "FrameRenderer", "RenderBackendError", "Replay", "VideoOptions",
           "check_video_path", "load_replay", "make_renderer", "n_frames", "render_video", "replay_of"]
