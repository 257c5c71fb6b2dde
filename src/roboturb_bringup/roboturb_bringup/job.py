"""What the main job's stages share (main_job.py runs them; contact_pass.py and report.py use
them): the job's configurations, its state, its failure, the progress line, and the two driver
commands every stage that moves the arm needs (the move to a start, the wait for acceptance).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from .launcher import Launcher, NodeDied


class JobFailed(RuntimeError):
    """A stage of the job failed; the message says which and why."""


def progress(pct: float, stage: str) -> None:
    print(f'[main_job] {pct:5.1f} %  {stage}', flush=True)


@dataclass(frozen=True)
class JobConfig:
    """A configuration of the main job: planner overrides, the scene, collision activation."""

    name: str
    planner: tuple = ()                  # '-p name:=value' overrides of the planner
    scene: str = 'config/scene.yaml'     # in share/roboturb_description
    smooth_activation: bool = True       # False: the thesis's abrupt switch only
    contact: bool = True
    torch_axis_free: bool = True         # False: the 6-D task (the tool's x on the plan)


CONFIGS = {
    'channel': JobConfig('channel'),
    # seed 001 §7.2-7.3: 20 mm between paths (beads across the region: about ten), contour at
    # 20 mm/s, layer 1 at 25 mm/s, one wall placed where the elbow meets it from the 7th bead,
    # the thesis's abrupt switch into collision mode
    'chapter7': JobConfig('chapter7', ('dc:=0.02', 'path_direction:=v', 'contour_speed:=0.02',
                                       'weld_speed:=0.025', 'curvature_window:=0.0',
                                       'smooth_window:=0.0'),
                          'config/scene_chapter7.yaml', False, False, False),
}


@dataclass
class ContactSettings:
    """The contact passes' parameters (SI units)."""

    contour_force: float = 5.0         # N: a pen on the contour (seed 001 §7.2.1)
    grind_force: float = 20.0          # N: the grinding pass over layer 1
    surface_offset: float = -5e-4      # m along the normal: the true blade beneath the scan
    stiffness: float = 3e4             # N/m of the tool on the blade
    contour_time_scale: float = 10.0   # simulated seconds per wall second (what the tick affords)
    layer_time_scale: float = 10.0
    end_margin_s: float = 0.2          # simulated s left out at the end (stamps to time: +-1 tick)


@dataclass
class Job:
    """What the stages share: the work folder, the launcher, the recorder, results."""

    work: Path
    time_scale: float
    launcher: Launcher
    recorder: object
    spin_once: Callable[[float], None]
    scene_file: str = ''
    plan: Optional[np.ndarray] = None
    stage_s: dict = field(default_factory=dict)
    exec_start: float = 0.0       # wall stamps (s) of the execution of layer 1
    exec_end: float = 0.0
    contact: ContactSettings = field(default_factory=ContactSettings)
    contact_runs: list = field(default_factory=list)
    config: JobConfig = CONFIGS['channel']
    drawing: object = None        # figures.Drawing: the report's figures, drawn aside
    started: float = field(default_factory=time.time)     # wall stamp (s) of the job's start

    def step(self) -> None:
        """Spin the recorder once; fail when a node died."""
        try:
            self.launcher.check_alive()
        except NodeDied as e:
            raise JobFailed(str(e)) from None
        self.spin_once(0.05)

    def spin_until(self, cond: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                raise JobFailed(f'timed out after {timeout} s waiting for {what}')
            self.step()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.spin_once(0.05)


def wait_accepted(job: Job, error_before: Optional[str], what: str) -> None:
    """Wait until the driver executes a trajectory just sent; fail with its reason when it
    refuses it (a new last_error).
    """
    rec = job.recorder

    def accepted() -> bool:
        error = rec.value('joint_driver', 'last_error')
        if error != error_before and 'rejected' in str(error):
            raise JobFailed(f'the driver refused {what}: {error}')
        return rec.value('joint_driver', 'state') == 'executing'
    job.spin_until(accepted, 30, f'the driver to accept {what}')


def move_to_start(job: Job, q_start: np.ndarray) -> None:
    """Bring the arm to the layer's first point (a command of its own, clear of the scene's
    walls: :func:`roboturb_bringup.moves.clear_move`), and wait until idle.
    """
    from std_msgs.msg import Header

    from roboturb_msgs_py import JOINT_NAMES, JointTrajectoryArrays, arrays_to_trajectory

    from .moves import NoClearMove, clear_move
    rec = job.recorder
    job.spin_until(lambda: rec.last_q is not None, 60, 'joint_states of the driver')
    job.spin_until(lambda: rec.command.get_subscription_count() > 0, 30,
                   'the driver to subscribe to its command topic')
    try:
        t, q = clear_move(rec.last_q, q_start, job.scene_file)
    except NoClearMove as e:
        raise JobFailed(str(e)) from None
    z = np.zeros_like(q)
    msg = arrays_to_trajectory(JointTrajectoryArrays(JOINT_NAMES, t, q, z, z), Header())
    before = rec.value('joint_driver', 'last_error')
    rec.command.publish(msg)
    wait_accepted(job, before, 'the move to the start')
    job.spin_until(lambda: rec.value('joint_driver', 'state') != 'executing',
                   float(t[-1]) / job.time_scale + 60, 'the move to the start')
    if rec.value('joint_driver', 'state') != 'idle':
        raise JobFailed(f'move to the start: {rec.value("joint_driver", "_message")}')
