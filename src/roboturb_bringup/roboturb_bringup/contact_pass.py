"""The main job's passes in contact with the blade (seed 002; seed 001 §7.2.1).

The thesis traced the erosion contour with a pen in contact and lost it wherever the surface
was not where the model put it (circles I and II of its Fig. 7.4). Here the driver simulates the
true blade (the scanner's blade without its noise, ``surface_offset`` off the scan along its
normal: 0.5 mm beneath it by default) as a compliant surface, and three passes run on it:

* the contour in position control, the tool pressed ``force / stiffness`` into the scanned
  surface (the IK's ``press_depth``: the preload a pen would have if the scan were right);
* the same trajectory in hybrid control (seed 002 eq. 24-29): position on the tangents and the
  orientation, the force setpoint along the torch axis;
* layer 1 in hybrid control at the grinding force (the deposited beads are not modelled: the
  tool presses on the true eroded blade, pits included).

Each pass: the surface off, a move to the pass's start, the surface and the mode on while the
arm is idle, then the trajectory with a zero stamp: it starts when the driver accepts it, whatever
the machine's load, at the simulated time the driver reports (``motion_origin_s``).
The force is the wrist sensor's (``/roboturb/wrench``, -F_z in torch_tip), the penetration is
computed here by forward kinematics of the recorded joints against the true surface, not taken
from the driver.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from roboturb_ik.joint_files import read_csv, write_csv

from . import figures
from .job import JobFailed, move_to_start, progress, wait_accepted

PASSES = ('contour_position', 'contour_hybrid', 'layer1_hybrid')


@dataclass
class PassResult:
    name: str
    mode: str
    setpoint_n: float
    t: np.ndarray              # s, simulated, from the trajectory's time origin
    force: np.ndarray          # N, the wrist sensor along the torch axis (into the surface)
    t_q: np.ndarray
    tip: np.ndarray            # (M, 3) m, by forward kinematics of the recorded joints
    penetration: np.ndarray    # (M,) m, against the true surface (> 0 in contact)
    window: tuple              # (start, end) s: the trajectory's points (after the approach)
    fault: str
    rate: float                # the driver's simulated seconds per wall second

    def summary(self) -> dict:
        a, b = self.window
        f = self.force[(self.t >= a) & (self.t <= b)]
        inside = (self.t_q >= a) & (self.t_q <= b)
        pen = self.penetration[inside]
        dt = float(np.median(np.diff(self.t_q))) if len(self.t_q) > 1 else 0.0
        out = int((pen <= 0.0).sum())
        return {
            'mode': self.mode, 'setpoint_n': self.setpoint_n,
            'duration_s': float(b - a), 'force_samples': int(len(f)),
            'mean_force_n': float(np.mean(f)) if len(f) else float('nan'),
            'mean_force_error_pct': (float(100 * (np.mean(f) - self.setpoint_n)
                                           / self.setpoint_n) if len(f) else float('nan')),
            'largest_force_deviation_n': (float(np.max(np.abs(f - self.setpoint_n)))
                                          if len(f) else float('nan')),
            'max_force_n': float(np.max(f)) if len(f) else float('nan'),
            'out_of_contact_s': out * dt,
            'out_of_contact_pct': float(100.0 * out / max(len(pen), 1)),
            'mean_penetration_m': float(np.mean(pen)) if len(pen) else float('nan'),
            'max_penetration_m': float(np.max(pen)) if len(pen) else float('nan'),
            'fault': self.fault, 'driver_real_time_factor': self.rate,
        }


def _driver_params(job, values: dict) -> None:
    # the node sets them one by one, in this order (hybrid needs the surface first)
    bad = job.recorder.set_parameters('joint_driver', values, job.spin_until)
    if bad:
        raise JobFailed(f'joint_driver rejected {sorted(values)}: {bad}')


def _execute(job, traj: dict, time_scale: float) -> tuple[float, str]:
    """Publish the trajectory (a zero stamp: from its acceptance); wait until it ends;
    (publish wall time, fault).
    """
    from std_msgs.msg import Header

    from roboturb_msgs_py import JOINT_NAMES, JointTrajectoryArrays, arrays_to_trajectory

    rec = job.recorder
    cols = [[traj[f'{k}_{j}'] for j in range(1, 8)] for k in ('q', 'qd', 'qdd')]
    q, qd, qdd = (np.stack(c, axis=1) for c in cols)
    published = time.time()
    before = rec.value('joint_driver', 'last_error')
    rec.command.publish(arrays_to_trajectory(
        JointTrajectoryArrays(JOINT_NAMES, traj['t'], q, qd, qdd), Header()))
    wait_accepted(job, before, 'the contact pass')
    job.spin_until(lambda: rec.value('joint_driver', 'state') != 'executing',
                   float(traj['t'][-1]) / time_scale + 60, 'the contact pass')
    job.spin_for(0.3)
    state = rec.value('joint_driver', 'state')
    return published, '' if state == 'idle' else rec.value('joint_driver', '_message')


def sim_clock(clock: list, published: float, time_scale: float
              ) -> Callable[[np.ndarray], np.ndarray]:
    """The simulated time, from the pass's time origin, of wall-clock stamps.

    ``clock``: the driver's diagnostics during the pass, (wall stamp, its simulated time,
    state, the accepted trajectory's origin), at 1 Hz and at each change of state: the first
    'executing' one follows the acceptance and gives the origin; between reports the clock is
    interpolated (the driver may run slower than ``time_scale`` under load). Without such a
    report (the pass was refused) the wall clock from the publication, scaled.
    """
    after = [c for c in clock if c[0] >= published]
    start = next((c for c in after if c[2] == 'executing' and np.isfinite(c[3])), None)
    if start is None or len(after) < 2:
        return lambda w: (np.asarray(w) - published) * time_scale
    origin = start[3]
    W = np.array([c[0] for c in after])
    S = np.array([c[1] for c in after])

    def sim(w):
        w = np.asarray(w, float)
        t = np.interp(w, W, S)
        t = np.where(w < W[0], S[0] + (w - W[0]) * time_scale, t)
        return np.where(w > W[-1], S[-1] + (w - W[-1]) * time_scale, t) - origin
    return sim


def run_pass(job, name: str, traj: dict, mode: str, force: float, time_scale: float,
             field) -> PassResult:
    """One pass (see the module docstring)."""
    from roboturb_ik.roboturb import RoboturbIK

    cfg, rec = job.contact, job.recorder
    _driver_params(job, {'control_mode': 'position', 'surface': False,
                         'time_scale': float(job.time_scale)})
    move_to_start(job, np.array([traj[f'q_{k}'][0] for k in range(1, 8)]))
    _driver_params(job, {'surface': True, 'surface_shape': 'blade',
                         'surface_offset': float(cfg.surface_offset),
                         'surface_stiffness': float(cfg.stiffness), 'control_mode': mode,
                         'contact_force': float(force), 'time_scale': float(time_scale)})
    rec.contact_js.clear()
    rec.contact_wrench.clear()
    rec.driver_clock.clear()
    rec.recording_contact = True
    published, fault = _execute(job, traj, time_scale)
    rec.recording_contact = False
    sim = sim_clock(rec.driver_clock, published, time_scale)
    w = np.array([c[0] for c in rec.driver_clock] or [0.0, 1.0])
    s_ = np.array([c[1] for c in rec.driver_clock] or [0.0, time_scale])
    rate = float((s_[-1] - s_[0]) / (w[-1] - w[0])) if w[-1] > w[0] else time_scale
    _driver_params(job, {'control_mode': 'position', 'surface': False,
                         'time_scale': float(job.time_scale)})
    t_f = sim([s for s, _ in rec.contact_wrench])
    f = np.array([-F[2] for _, F in rec.contact_wrench])      # torch_tip z: into the surface
    t_q = sim([s for s, _ in rec.contact_js])
    fk = RoboturbIK()
    tip = np.array([fk.tool_pose(q)[:3, 3] for _, q in rec.contact_js]).reshape(-1, 3)
    return PassResult(name, mode, force, t_f, f, t_q, tip, field.depths(tip),
                      (float(traj['t'][0]), float(traj['t'][-1]) - cfg.end_margin_s), fault,
                      rate)


def stage_contact(job) -> None:
    """Solve the contour and layer 1 pressed on the scan, then run the three passes."""
    from roboturb_sim.surfaces import blade_field

    cfg, rec = job.contact, job.recorder
    progress(76, 'contact passes: IK of the contour and layer 1 pressed on the scanned blade')
    folder = job.work / 'ik_contact'
    bad = rec.set_parameters('ik', {'press_depth': cfg.contour_force / cfg.stiffness,
                                    'output_dir': str(folder)}, job.spin_until)
    if bad:
        raise JobFailed(f'ik rejected the parameters: {bad}')
    ok, message = rec.trigger('/ik/solve', job.spin_until, 300)
    if not ok:
        raise JobFailed(f'IK of the contact passes failed: {message}')
    contour, layer1 = (read_csv(folder / f'layer_{k}.csv') for k in (0, 1))
    field = blade_field(offset=cfg.surface_offset)
    specs = ((PASSES[0], contour, 'position', cfg.contour_force, cfg.contour_time_scale),
             (PASSES[1], contour, 'hybrid', cfg.contour_force, cfg.contour_time_scale),
             (PASSES[2], layer1, 'hybrid', cfg.grind_force, cfg.layer_time_scale))
    job.contact_runs = []
    for k, (name, traj, mode, force, scale) in enumerate(specs):
        progress(80 + 5 * k, f'contact pass {name}: {mode} at {force:g} N, '
                             f'{traj["t"][-1]:.0f} s at time scale {scale:g}')
        job.contact_runs.append(run_pass(job, name, traj, mode, force, scale, field))


def write_contact_report(job) -> dict:
    """contact.csv, the two contact figures; the summary's ``contact`` section."""
    runs: list[PassResult] = job.contact_runs
    cols = {'pass': [], 't': [], 'force_n': [], 'penetration_m': []}
    for k, r in enumerate(runs):
        # force and penetration on the joint-state stamps (the driver publishes both per tick)
        f = np.interp(r.t_q, r.t, r.force) if len(r.t) else np.full(len(r.t_q), np.nan)
        cols['pass'].append(np.full(len(r.t_q), k))
        cols['t'].append(r.t_q)
        cols['force_n'].append(f)
        cols['penetration_m'].append(r.penetration)
    write_csv(Path(job.work) / 'contact.csv', {k: np.concatenate(v) for k, v in cols.items()})
    job.drawing.draw(figures.contact_figures, job.work, runs)
    out = {r.name: r.summary() for r in runs}
    for name, s in out.items():
        if s['force_samples'] < 10:
            raise JobFailed(f'contact pass {name}: only {s["force_samples"]} force samples')
        if s['mode'] == 'hybrid' and s['fault']:
            raise JobFailed(f'contact pass {name} (hybrid) faulted: {s["fault"]}')
    out['csv_pass_index'] = {name: k for k, name in enumerate(r.name for r in runs)}
    out['settings'] = asdict(job.contact)
    return out
