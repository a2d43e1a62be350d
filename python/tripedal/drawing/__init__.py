"""A drawing of the robot at any instant of a run, and animations of whole runs.

The drawing shows the body (the triangle of the three hinges at radius ``R``), the limbs of
length ``l`` at their angles ``phi_i``, the contact points coloured by whether the foot sticks
or slips (slip speed against ``Robot.friction_eps``), the friction forces as arrows, the normal
forces as marker area, the heading (limb 1) and the wind. Positions are drawn in centimetres.

Geometry and forces come from the Rust core (:mod:`tripedal.kinematics`), at the trajectory's
states (see :mod:`.robot` for how instants between its rows are drawn).

Two modules: :mod:`.robot` (the robot at given instants, its artist and figures) and
:mod:`.animation` (animations of whole runs); every name is importable from here.
"""

from .animation import (
    ANIMATION_SUFFIXES,
    MAX_FRAMES,
    AnimationStats,
    animate,
    animate_follow,
    animate_kinematics,
    animate_poses,
    check_animation_path,
    ffmpeg_executable,
)
from .robot import BODY_COLOR, SLIP_COLOR, STICK_COLOR, Kinematics, RobotArtist, draw_robot, kinematics, legend_handles, pose_kinematics, snapshot

__all__ = [
    "ANIMATION_SUFFIXES",
    "BODY_COLOR",
    "MAX_FRAMES",
    "SLIP_COLOR",
    "STICK_COLOR",
    "AnimationStats",
    "Kinematics",
    "RobotArtist",
    "animate",
    "animate_follow",
    "animate_kinematics",
    "animate_poses",
    "check_animation_path",
    "draw_robot",
    "ffmpeg_executable",
    "kinematics",
    "legend_handles",
    "pose_kinematics",
    "snapshot",
]
