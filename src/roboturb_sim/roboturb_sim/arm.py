"""The Roboturb as the simulated driver knows it, made once from the robot data: its dynamic
model (the plant, seed 000 ch. 2), the kinematic model, the joint limits (with accelerations),
the encoders, the torch and the initial posture; and the driver built on them, as the
joint_driver node builds it. No ROS imports.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from roboturb_description.model import (
    Model,
    encoder_counts,
    initial_configuration,
    limit_arrays,
    roboturb_model,
)

from .driver import JointDriver
from .driver_settings import DriverSettings
from .dynamics import ArmModel, roboturb_dynamics
from .guard import GuardGeometry
from .trajectory_plan import Limits


@dataclass(frozen=True)
class RoboturbArm:
    """The arm's data: ``plant`` (:class:`ArmModel`), ``kin`` (the description's model),
    ``limits`` (7,) each, ``counts`` encoder counts per m or rad (7,), ``q0`` the robot data's
    initial posture (7,) (m, rad).
    """

    plant: ArmModel
    kin: Model
    limits: Limits
    counts: np.ndarray
    q0: np.ndarray

    @property
    def T_last_tool(self) -> np.ndarray:
        """The torch tip frame in the last link (4, 4); z is the torch axis."""
        return self.kin.T_tool

    @property
    def p_last_tool(self) -> np.ndarray:
        """The torch tip in the last link (3,) m."""
        return self.kin.T_tool[:3, 3]

    def driver(self, settings: Optional[DriverSettings] = None,
               q0: Optional[Sequence[float]] = None,
               geometry: Optional[GuardGeometry] = None) -> JointDriver:
        """A driver of this arm at ``q0`` (default: the initial posture), guarding ``geometry``
        (None: nothing to guard); the limits are its own copy.
        """
        L = self.limits
        limits = Limits(L.lower.copy(), L.upper.copy(), L.velocity.copy(), L.effort.copy(),
                        L.acceleration.copy())
        return JointDriver(self.plant, limits, self.counts, settings,
                           self.q0 if q0 is None else q0, tool=self.T_last_tool,
                           geometry=geometry)


def roboturb_arm() -> RoboturbArm:
    """The Roboturb of the installed robot data (roboturb_description)."""
    kin = roboturb_model()
    lim = limit_arrays(kin)
    return RoboturbArm(roboturb_dynamics(), kin,
                       Limits(lim['lower'], lim['upper'], lim['velocity'], lim['effort'],
                              lim['acceleration']),
                       encoder_counts(kin), np.array(initial_configuration(kin), float))
