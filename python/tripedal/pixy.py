"""The authors' camera, a Pixy2 above the table: its frame and the set-up's scale.

One place for the numbers that the simulated plant (:class:`tripedal.plant.SimulatedPlant`),
the host's settings (:class:`tripedal.hardware.HardwareSettings`) and the emulated camera board
(:mod:`tripedal.hardware.emulator`) share. The scale is the authors' calibration: two blocks
32 in apart are 263 px apart in the frame.
"""

from __future__ import annotations

__all__ = ["CALIBRATION_PX", "CALIBRATION_SPAN_IN", "FRAME_PX", "INCHES_PER_M", "METRES_PER_PX", "Y_FLIP_PX"]

#: The Pixy2 colour-connected-components frame [px] (width, height): block coordinates are
#: integers ``0 <= x < 316``, ``0 <= y < 208``.
FRAME_PX = (316, 208)
#: Pixels between the two calibration blocks [px], what the camera board prints at boot.
CALIBRATION_PX = 263
#: Distance between the two calibration blocks [in].
CALIBRATION_SPAN_IN = 32.0
#: Inches per metre [in/m], as the authors convert.
INCHES_PER_M = 39.37
#: Metres per pixel of the authors' set-up [m/px]: 1 / (263/32 px per inch x 39.37 inch per m).
METRES_PER_PX = 1.0 / (CALIBRATION_PX / CALIBRATION_SPAN_IN * INCHES_PER_M)
#: The host flips the camera's y axis (which points down the image) about this row [px]:
#: ``y' = Y_FLIP_PX - y``.
Y_FLIP_PX = 160.0
