"""Drive the real robot: serial drivers for the authors' two Arduino boards, the marker pose
estimator, a :class:`tripedal.plant.Plant` on top of them, and a CSV run log.

Protocols (both boards 115200 baud 8N1, Arduino ``println`` lines end in ``\\r\\n``):

* Motor board: opening the port resets it; after boot it prints ``0``. A command is exactly 3
  raw bytes ``a_i + 60`` (whole degrees, limb 1 = lead limb first, then CCW); a first byte 0 means
  "do not move". It then runs ``phi_i = a_i sin(2 pi t)`` for 2 cycles at 1 Hz and prints ``0``.
* Camera board (Pixy2): after boot it prints ``calibration is N``; on the byte ``0`` it prints
  three lines (signature, x, y in pixels) per small block of the current frame, and nothing else,
  so a frame ends with silence.

Modules: :mod:`.settings` (:class:`HardwareSettings`), :mod:`.clock` (the injected clock and the
deadline helper), :mod:`.transport` (ports and the reader threads), :mod:`.motor` and
:mod:`.camera` (the two protocols), :mod:`.pose` (the marker pose estimator), :mod:`.runlog`
(the CSV log, locked against other runs), :mod:`.rescue` (outputs checked before a port is
opened; measured data saved elsewhere when a late write fails), :mod:`.plot` (its figure),
:mod:`.plant` (:class:`HardwarePlant`), :mod:`.emulator` (the virtual robot: both boards
byte for byte over pseudo-terminals, moved by :mod:`.emulator_physics`). Importing this
package does not import pyserial; opening a port does. Every wait has a deadline; every serial
error becomes a :class:`HardwareError` subclass naming the port and what to check. Robot
durations are ``speed`` times shorter on the host's clock, so the same code drives the virtual
robot running ``speed`` times faster than real time. Loggers: ``tripedal.hardware.motor`` and
``tripedal.hardware.camera`` (every line in and out at debug level), ``tripedal.hardware``
(events).
"""

from ..exceptions import BoardNotAnswering, EchoingBoard, HardwareError, NoValidPose, PortLost, ReadyTimeout
from .camera import Block, CameraBoard, Frame
from .clock import Clock, Deadline, WallClock
from .motor import MotorBoard, encode_command, quantise_amplitudes
from .plant import HardwarePlant, HardwareStats
from .plot import plot_run
from .pose import PoseEstimate, estimate_pose
from .runlog import LOG_COLUMNS, LOG_KINDS, RunLog, RunRecord, read_run_log
from .settings import DEFAULT_METRES_PER_PX, HardwareSettings
from .transport import Line, LineCounters, LineReader

__all__ = [
    "DEFAULT_METRES_PER_PX",
    "LOG_COLUMNS",
    "LOG_KINDS",
    "Block",
    "BoardNotAnswering",
    "CameraBoard",
    "Clock",
    "Deadline",
    "EchoingBoard",
    "Frame",
    "HardwareError",
    "HardwarePlant",
    "HardwareSettings",
    "HardwareStats",
    "Line",
    "LineCounters",
    "LineReader",
    "MotorBoard",
    "NoValidPose",
    "PortLost",
    "PoseEstimate",
    "ReadyTimeout",
    "RunLog",
    "RunRecord",
    "WallClock",
    "encode_command",
    "estimate_pose",
    "plot_run",
    "quantise_amplitudes",
    "read_run_log",
]
