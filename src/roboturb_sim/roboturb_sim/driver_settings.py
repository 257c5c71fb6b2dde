"""The driver's settings (the joint_driver node's parameters), the combinations it refuses,
and the contact surface they describe.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Optional

import numpy as np

from roboturb_msgs_py.params import param

from .contact_loop import HYBRID, IMPEDANCE, POSITION
from .control_loop import CONTROLLERS, EQ_3_17
from .surfaces import HeightField, blade_field, plane_field


def _check_controller(v) -> Optional[str]:
    return None if v in CONTROLLERS else f'must be one of {sorted(CONTROLLERS)}'


CONTROL_MODES = {'position': POSITION, 'hybrid': HYBRID, 'impedance': IMPEDANCE}
SURFACE_SHAPES = ('plane', 'blade')


def _check_mode(v) -> Optional[str]:
    return None if v in CONTROL_MODES else f'must be one of {list(CONTROL_MODES)}'


def _check_shape(v) -> Optional[str]:
    return None if v in SURFACE_SHAPES else f'must be one of {list(SURFACE_SHAPES)}'


def check_driver_settings(s: 'DriverSettings') -> Optional[str]:
    """The reason a combination of settings is refused, or None."""
    if s.control_mode != 'position' and not s.surface:
        return (f'control_mode {s.control_mode} needs surface:=true (the contact surface it '
                'acts on)')
    if s.surface and np.linalg.norm(s.surface_normal) < 1e-9:
        return 'surface_normal must be a non-zero 3-vector'
    if s.surface and CONTROLLERS[s.controller] != EQ_3_17:
        return (f'controller {s.controller} is not available with surface:=true: the contact '
                'loop applies the linearizing law (eq. 3.17) in every control mode; set '
                'controller:=linearizing')
    if s.surface and s.continuous:
        return ('continuous (the control law in every RK4 stage) is not available with '
                'surface:=true: the contact loop holds the law over each control step')
    if s.contact_force >= s.max_force:
        return f'contact_force ({s.contact_force}) must be below max_force ({s.max_force})'
    return None


@dataclass
class DriverSettings:
    """Control and safety settings of the driver (parameters of the joint_driver node)."""

    control_rate: float = param(1000.0, 'control and integration rate, Hz (simulated time)',
                                10.0, 20000.0)
    controller: str = param('linearizing', "'linearizing' = 'eq_3_17' (seed 000, PD inside D), "
                            "'eq_3_20' (computed torque, PD outside D: kp, kd in N m/rad) or "
                            "'pd' (PD with gravity compensation)", check=_check_controller)
    kp: float = param(400.0, 'position gain of the error dynamics e" + kd e\' + kp e = 0, 1/s^2',
                      0.0, 1e6)
    kd: float = param(40.0, 'velocity gain of the error dynamics, 1/s', 0.0, 1e4)
    path_tolerance: float = param(0.05, 'tracking error that aborts, m or rad per joint',
                                  1e-6, 10.0)
    encoders: bool = param(True, 'quantize measured positions to the encoder counts')
    controller_mass_error: float = param(0.0, "relative error of the controller model's masses "
                                         "(the controller's masses = plant's x (1 + this))",
                                         -0.9, 10.0)
    control_mode: str = param('position', "'position' (the trajectory, whatever the surface "
                              "does), 'hybrid' (seed 002 eq. 24-29: position on the surface "
                              "tangents and orientation, contact_force along the torch axis) or "
                              "'impedance' (eq. 18: the tip a mass-spring-damper about the "
                              "trajectory's, impedance_* parameters)", check=_check_mode)
    surface: bool = param(False, 'simulate the true surface the tool tip can touch (compliant)')
    surface_shape: str = param('plane', "'plane' (surface_point, surface_normal) or 'blade' "
                               "(the surface_measurement node's default blade and crater, "
                               "noiseless, moved surface_offset along its normal)",
                               check=_check_shape)
    surface_point: tuple = param((0.0, 0.0, -1.0), 'plane: a point of the true surface, m '
                                 '(roboturb_base)', -10.0, 10.0, 3)
    surface_normal: tuple = param((0.0, 0.0, 1.0), 'plane: its normal, out of the material',
                                  -1.0, 1.0, 3)
    surface_offset: float = param(0.0, 'the true surface moved along its normal (out of the '
                                  'material: towards the tool), m', -0.05, 0.05)
    surface_stiffness: float = param(3e4, 'normal stiffness of the surface, N/m', 1.0, 1e7)
    surface_damping: float = param(100.0, 'normal damping of the surface, N s/m', 0.0, 1e5)
    surface_friction: float = param(0.3, 'Coulomb friction coefficient tool/surface', 0.0, 2.0)
    surface_slip_speed: float = param(5e-3, 'below this sliding speed friction is viscous '
                                      '(mu F_n / slip speed, N s/m), m/s; the 1 kHz RK4 needs it '
                                      'above about mu F_n dt / (2.8 m_tip)', 1e-5, 1.0)
    contact_force: float = param(5.0, 'hybrid mode: force setpoint along the torch axis (into '
                                 'the surface), N', 0.0, 500.0)
    force_gain: float = param(20.0, 'hybrid mode: integral gain of the force law, 1/s',
                              0.0, 1000.0)
    normal_damping: float = param(200.0, 'hybrid mode: damping along the normal, N s/m',
                                  0.0, 1e5)
    impedance_mass: tuple = param((2.0, 2.0, 2.0, 0.02, 0.02, 0.02),
                                  'impedance mode: M_d diagonal (x, y, z in kg; rotations in '
                                  'kg m^2)', 1e-4, 1e3, 6)
    impedance_stiffness: tuple = param((4000.0, 4000.0, 4000.0, 20.0, 20.0, 20.0),
                                       'impedance mode: K_d diagonal (N/m; N m/rad)',
                                       0.0, 1e7, 6)
    impedance_damping_ratio: float = param(0.8, 'impedance mode: zeta of every axis, D_d = '
                                           '2 zeta sqrt(M_d K_d)', 0.0, 5.0)
    max_force: float = param(60.0, 'a normal force above this is a fault, N', 0.1, 1e4)
    max_depth: float = param(0.005, 'a penetration beyond this is a fault, m', 1e-5, 0.1)
    contact_lost_time: float = param(0.05, 'out of contact this long after contact: a fault, s',
                                     1e-3, 10.0)
    sensor_bias: tuple = param((0.0, 0.0, 0.0), 'wrist sensor bias (an untared sensor): the '
                               'force it reads with no load, N, torch_tip frame', -100.0, 100.0,
                               3)
    sensor_noise: float = param(0.05, 'wrist sensor noise on the normal force, N (one sigma)',
                                0.0, 10.0)
    guard: bool = param(True, "check every commanded motion against the scene's walls and "
                        'stop the arm near one (false: no guard, for studies; said on '
                        '/diagnostics)')
    guard_margin: float = param(0.0, 'protective stop where a monitored point comes closer '
                                'than this to a wall while the arm moves, m (0: half the '
                                "scene's distmin)", 0.0, 1.0)
    guard_tolerance: float = param(1e-3, 'a commanded motion is refused where a monitored point '
                                   'comes closer than distmin less this to a wall, m (the IK '
                                   'holds a point at distmin at its samples; between them the '
                                   'interpolated motion of the default layer 1 cuts 0.47 mm into '
                                   'it)', 0.0, 0.01)
    continuous: bool = False               # control law in every RK4 stage (validation only)

    def height_field(self) -> HeightField:
        """The true surface (:mod:`roboturb_sim.surfaces`)."""
        if self.surface_shape == 'blade':
            return blade_field(offset=self.surface_offset)
        n = np.asarray(self.surface_normal, float)
        n = n / np.linalg.norm(n)
        return plane_field(np.asarray(self.surface_point, float) + self.surface_offset * n, n)

    def impedance_arrays(self) -> np.ndarray:
        """[M_d, D_d, K_d] diagonals (18,) of the impedance mode."""
        M = np.asarray(self.impedance_mass, float)
        K = np.asarray(self.impedance_stiffness, float)
        return np.concatenate([M, 2.0 * self.impedance_damping_ratio * np.sqrt(M * K), K])

    def contact_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(env [k, d, mu, v_slip], force [f_d, k_fi, d_n, f_max, depth_max, lost_max,
        noise]) for the compiled contact loop.
        """
        env = np.array([self.surface_stiffness, self.surface_damping, self.surface_friction,
                        self.surface_slip_speed])
        force = np.array([self.contact_force, self.force_gain, self.normal_damping,
                          self.max_force, self.max_depth, self.contact_lost_time,
                          self.sensor_noise])
        return env, force


@lru_cache(maxsize=8)
def _field_arrays(shape: str, offset: float, point: tuple, normal: tuple
                  ) -> tuple[np.ndarray, np.ndarray]:
    return DriverSettings(surface_shape=shape, surface_offset=offset, surface_point=point,
                          surface_normal=normal).height_field().arrays()


def surface_arrays(s: DriverSettings) -> tuple[np.ndarray, np.ndarray]:
    """The true surface's (geo, H) for the contact loop, cached (the blade takes ~50 ms: a
    node builds it before it takes the control loop's lock).
    """
    return _field_arrays(s.surface_shape, float(s.surface_offset),
                         tuple(map(float, s.surface_point)), tuple(map(float, s.surface_normal)))


# the settings of the control law: they change only while the brakes hold the arm, and the
# brakes release only for a law that has held the arm at rest (JointDriver.hold_test)
CONTROLLER_FIELDS = ('controller', 'kp', 'kd', 'controller_mass_error', 'control_rate',
                     'encoders', 'continuous')
SURFACE_FIELDS = ('surface', 'surface_shape', 'surface_point', 'surface_normal',
                  'surface_offset')
