"""Closed-loop path following: the paper's PI controller, its basic position update, a
model-predictive follower, and the loop that drives a plant.

* :mod:`.base`: the :class:`Controller` protocol (what the loop calls: ``reset``, ``observe``
  the outcome of the last command, ``decide`` the next from a pose) and :class:`ControlStep`;
  ``Controller.pi()``, ``Controller.basic()`` and ``Controller.mpc()`` build the built-in ones.
* :mod:`.pi`: the paper's PI controller (:class:`PIController`, :class:`PISettings`) and basic
  position update (:class:`BasicController`, :class:`BasicSettings`).
* :mod:`.mpc`: the model-predictive, time-aware follower (:class:`ModelPredictiveController`,
  :class:`MPCSettings`), which learns a wind force and the limbs' gain errors by least squares
  in :mod:`.estimator`.
* :mod:`.diagnosis`: :class:`FaultDetector`, which notices a stuck limb from the motion, and
  :class:`FaultSettings`, what the PI controller knows to plan around one or notice it.
* :mod:`.loop`: :func:`follow_path`, :class:`FollowResult` and :class:`CommandRecord`.

The controllers are siblings, each with only its own settings. The path geometry they use
(:func:`~tripedal.paths.line_error`, :func:`~tripedal.paths.path_distance`) is in
:mod:`tripedal.paths`; the gait selection in :mod:`tripedal.selection`.
"""

from ..paths import line_error, path_distance
from ..selection import Selector, map_selector
from .base import Controller, ControlStep, default_selector
from .diagnosis import Diagnosis, FaultDetector, FaultSettings
from .loop import CommandRecord, FollowResult, follow_path
from .mpc import ModelPredictiveController, MPCSettings
from .pi import BasicController, BasicSettings, PIController, PISettings

__all__ = [
    "BasicController",
    "BasicSettings",
    "CommandRecord",
    "ControlStep",
    "Controller",
    "Diagnosis",
    "FaultDetector",
    "FaultSettings",
    "FollowResult",
    "MPCSettings",
    "ModelPredictiveController",
    "PIController",
    "PISettings",
    "Selector",
    "default_selector",
    "follow_path",
    "line_error",
    "map_selector",
    "path_distance",
]
