"""The host's settings for both boards and the pose estimator (:class:`HardwareSettings`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

from .. import _validation as check
from ..exceptions import InvalidParameterError
from ..pixy import FRAME_PX, METRES_PER_PX, Y_FLIP_PX

__all__ = ["DEFAULT_METRES_PER_PX", "HARDWARE_LIMBS", "HardwareSettings", "three_limbed"]

#: The limbs the hardware drives: the authors' motor board takes three amplitudes, the camera
#: tracks three markers, and the calibration fits the three-limb maps.
HARDWARE_LIMBS = 3

#: Metres per pixel [m/px] of the authors' set-up (263 px between calibration blocks 32 in
#: apart): :data:`tripedal.pixy.METRES_PER_PX`.
DEFAULT_METRES_PER_PX = METRES_PER_PX


def three_limbed(name: str, robot: Any) -> Any:
    """``robot`` (a :class:`~tripedal.Robot`, or None) if it has three limbs, as the hardware
    path (``run``, ``calibrate``, the virtual robot) drives; another count is refused naming
    ``name``."""
    n = getattr(robot, "n_limbs", HARDWARE_LIMBS)
    if n != HARDWARE_LIMBS:
        raise InvalidParameterError(
            f"{name} is a robot of {n} limbs: the hardware (the authors' firmware, motor board, camera markers and calibration) "
            f"drives {HARDWARE_LIMBS} limbs only; simulate other robots with tripedal.simulate or the simulated plant",
            name,
            f"a robot of {n} limbs",
            f"a robot of {HARDWARE_LIMBS} limbs",
        )
    return robot


@dataclass(frozen=True)
class HardwareSettings:
    """Everything the drivers and the plant need; defaults are the authors' set-up.

    Motor board: ``limit_deg`` [deg]: amplitudes are rounded to whole degrees and clamped to
    ``[-limit_deg, limit_deg]`` (default 30; 1 to 59, so no byte is 0 = "do not move").
    ``cycles_per_command`` (2) at ``frequency`` [Hz] (1.0) is what the firmware runs per
    command. ``boot_timeout`` [s] (5.0): longest wait for a board's boot line after opening
    (an Arduino resets on open and boots in about 0.5-2 s). ``ready_margin`` [s] (2.0): a
    ready line later than the command's duration plus this is a fault. ``ready_tolerance``
    (0.03): how far the board's clock may be off, as a fraction of the command's duration. A
    ready line sooner than ``1 - ready_tolerance`` of the duration after the command went out
    did not end it: it is a stray or duplicate line, or the boot line of a board that rebooted
    mid-command; the host waits out the command (duration plus ``ready_margin``) and a
    missing second ready line means a reboot. A working board has printed its ready line by
    ``1 + ready_tolerance`` of the duration plus ``link_latency`` [s] (0.01: the longest a
    command takes from the host to the board); a ready line sooner than that is taken as the
    end only once that time has passed, so that a duplicate arriving just before the real
    line cannot start the next command while the board still runs.

    Camera board: ``frame_gap`` [s] (0.05): silence that ends a frame (also the wait for a
    frame with no blocks). ``frame_timeout`` [s] (0.5): longest one frame may take.
    ``sample_interval`` [s, robot time] (0.1): least time between frame requests while the
    limbs move. ``pose_timeout`` [s] (2.0): longest wait for a valid pose (in ``observe`` and
    after each command). ``frame_width_px`` x ``frame_height_px`` (316 x 208, Pixy2): blocks
    outside are dropped. ``y_flip_px`` (160): ``y' = y_flip_px - y``. ``metres_per_px`` [m/px]
    (1/(263/32 x 39.37)). ``lead_signature`` (2): the lead limb's marker (a Pixy2 signature, 1..7). ``marker_signature``
    (None): the other two markers' signature (1..7), None accepts any but the lead's.
    ``marker_side`` [m] (0.05 sqrt 3 = 0.0866): side of the marker triangle (markers over the
    hinges, ``R sqrt 3``). ``side_tolerance`` [m] (0.012): a frame whose best three markers
    have a side further than this from ``marker_side`` is rejected. ``max_blocks`` (64): blocks
    per frame the estimator considers at most (the nearest to the last pose when it is known,
    else the first reported; the plant logs when a frame had more). ``nearest_blocks`` (12):
    with a last pose known, only this many blocks nearest to it are considered.

    Both: ``baudrate`` (115200); ``exclusive`` (True): lock each port (pyserial
    ``exclusive=True``; ignored by URL types without locks); ``speed`` (1.0): the boards run
    this many times faster than real time (only the virtual robot does; robot durations and
    sample times are divided by it, transport timeouts are not). Every time without "robot
    time" above is seconds of the host's clock.
    """

    baudrate: int = 115200
    limit_deg: float = 30.0
    cycles_per_command: int = 2
    frequency: float = 1.0
    boot_timeout: float = 5.0
    ready_margin: float = 2.0
    ready_tolerance: float = 0.03
    link_latency: float = 0.01
    frame_gap: float = 0.05
    frame_timeout: float = 0.5
    sample_interval: float = 0.1
    pose_timeout: float = 2.0
    frame_width_px: int = FRAME_PX[0]
    frame_height_px: int = FRAME_PX[1]
    y_flip_px: float = Y_FLIP_PX
    metres_per_px: float = METRES_PER_PX
    lead_signature: int = 2
    marker_signature: Optional[int] = None
    marker_side: float = 0.05 * math.sqrt(3.0)
    side_tolerance: float = 0.012
    max_blocks: int = 64
    nearest_blocks: int = 12
    exclusive: bool = True
    speed: float = 1.0

    def __post_init__(self) -> None:
        def name(field: str) -> str:
            return f"HardwareSettings.{field}"

        for field in (
            "frequency",
            "boot_timeout",
            "frame_gap",
            "frame_timeout",
            "pose_timeout",
            "metres_per_px",
            "marker_side",
            "side_tolerance",
            "speed",
        ):
            check.positive(name(field), getattr(self, field))
        for field in ("ready_margin", "sample_interval", "link_latency"):
            check.non_negative(name(field), getattr(self, field))
        for field in ("baudrate", "cycles_per_command", "frame_width_px", "frame_height_px", "max_blocks"):
            check.integer(name(field), getattr(self, field), minimum=1)
        check.integer(name("nearest_blocks"), self.nearest_blocks, minimum=3)  # a pose needs three markers
        check.in_range(name("limit_deg"), self.limit_deg, 1.0, 59.0, "deg (a byte a + 60 must stay in 1..119)")
        if not (check.real(name("ready_tolerance"), self.ready_tolerance) >= 0 and self.ready_tolerance < 0.5):
            raise InvalidParameterError.of(name("ready_tolerance"), self.ready_tolerance, "0 <= ready_tolerance < 0.5 (of the command's duration)")
        check.finite(name("y_flip_px"), self.y_flip_px, "px")
        check.integer(name("lead_signature"), self.lead_signature, minimum=1, maximum=7, unit="a Pixy2 colour signature")
        if self.marker_signature is not None:
            check.integer(name("marker_signature"), self.marker_signature, minimum=1, maximum=7, unit="a Pixy2 colour signature, or None")
        if self.marker_signature == self.lead_signature:
            raise InvalidParameterError.of(
                name("marker_signature"), self.marker_signature, f"None or a signature other than lead_signature = {self.lead_signature}"
            )
        check.flag(name("exclusive"), self.exclusive)

    @property
    def command_duration(self) -> float:
        """One command in robot time [s]: ``cycles_per_command / frequency``."""
        return self.cycles_per_command / self.frequency

    @property
    def command_wall_duration(self) -> float:
        """One command in host-clock time [s]: ``command_duration / speed``."""
        return self.command_duration / self.speed
