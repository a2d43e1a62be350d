"""The virtual robot's former place: it is :mod:`tripedal.hardware.emulator` now (its physics in
:mod:`tripedal.hardware.emulator_physics`). These names stay importable from here so that code
written against ``tripedal.virtual_robot`` keeps working."""

from .hardware.emulator import Physics, SimulatorPhysics, VirtualFaults, VirtualRobot, VirtualRobotSettings

__all__ = ["Physics", "SimulatorPhysics", "VirtualFaults", "VirtualRobot", "VirtualRobotSettings"]
