"""The main job: the whole node graph reproduces the thesis's experiments (seed 001, §7).

Launches the four nodes as separate processes over DDS (the role of `ros2 launch`; the wheels
lack it) with their parameter files, in an isolated ROS_DOMAIN_ID unless one is given, and runs
named stages: measurement and plan (contour and all layers) -> IK of the contour and layer 1
without obstacles -> IK in the scene of the default scene file (its wall and monitored point)
-> the driver (started with the other nodes, holding still) moves the arm to the layer's
start, then, on the job's explicit command (``/ik/execute``), executes the layer
(``--time-scale`` faster than real time) while a recorder collects joint states -> passes in
contact with the true blade, 0.5 mm off the scan (the contour at 5 N in position and in hybrid
control, layer 1 at 20 N in hybrid control: :mod:`roboturb_bringup.contact_pass`). Beside it,
from the start, the thesis's chapter-7 experiment runs as a job of its own in ``chapter7/``
(this command in another process, its nodes in the domain it leases). Writes the report (CSV,
.dat, PNG figures, summary.json) to the output folder, replaced atomically at the end. Exits
non-zero when a node dies or the report is not consistent (a non-finite figure, missing
samples).

    ros2 run roboturb_bringup main_job [--out out] [--time-scale 10] [--domain N] [--no-contact]
        [--config channel|chapter7] [--no-chapter7]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np

from roboturb_msgs_py.files import replace_dir_atomic
from roboturb_msgs_py.processes import PARENT_PID_ENV, NodeProcess

from .contact_pass import stage_contact
from .job import CONFIGS, Job, JobConfig, JobFailed, move_to_start, progress, wait_accepted
from .launcher import Launcher, share_file


def stage_plan(job: Job) -> None:
    """Start the scanner, planner, IK and driver; wait for the plan."""
    from roboturb_msgs_py import cloud_to_plan
    from roboturb_planner.planner import write_plan_csv
    L = job.launcher
    progress(0, 'launching surface_measurement, planner, ik, joint_driver '
                f'(ROS_DOMAIN_ID={L.domain_id})')
    L.start('surface_measurement', [f'scene_file:={job.scene_file}'])
    L.start('planner', list(job.config.planner))
    # first without obstacles (free mode, for comparison): an explicit choice
    L.start('ik', [f'output_dir:={job.work / "ik_free"}', 'scene_file:=none',
                   f'torch_axis_free:={str(job.config.torch_axis_free).lower()}'])
    # the driver holds the arm still until it is commanded (stage_execute); started now, its
    # start-up and its DDS matches are over before then
    L.start('joint_driver', [f'time_scale:={job.time_scale}', f'scene_file:={job.scene_file}'])
    progress(5, 'measuring and planning')
    job.spin_until(lambda: job.recorder.plan is not None, 300, 'roboturb/plan')
    job.plan = cloud_to_plan(job.recorder.plan)
    write_plan_csv(job.work / 'plan.csv', job.plan)
    progress(30, f'plan received: {len(job.plan)} points, {int(job.plan["layer"].max())} '
                 'layers; IK without obstacles')


def stage_ik_free(job: Job) -> None:
    """Wait for the IK's first solution (no obstacles)."""
    rec = job.recorder

    def solved() -> bool:
        if rec.value('ik', 'state') == 'waiting' and rec.value('ik', 'last_error') != 'none':
            raise JobFailed(f'IK failed: {rec.value("ik", "last_error")}')
        return rec.number('ik', 'solutions', 0) >= 1
    job.spin_until(solved, 300, 'the IK of the contour and layer 1')


def stage_ik_scene(job: Job) -> None:
    """Solve again with the obstacles of the scene file: with the thesis's abrupt switch into
    collision mode (``ik_collision_abrupt``, for comparison), then with smooth activation (the
    solution the driver executes).
    """
    rec = job.recorder
    progress(40, f'IK in the scene {job.scene_file}')
    for folder, smooth in (('ik_collision_abrupt', False),
                           ('ik_collision', job.config.smooth_activation)):
        bad = rec.set_parameters('ik', {'scene_file': job.scene_file,
                                        'smooth_activation': smooth,
                                        'output_dir': str(job.work / folder)}, job.spin_until)
        if bad:
            raise JobFailed(f'ik rejected the parameters: {bad}')
        ok, message = rec.trigger('/ik/solve', job.spin_until, 300)
        if not ok:
            raise JobFailed(f'IK in the scene ({folder}) failed: {message}')


def stage_execute(job: Job) -> None:
    """Move to the start, command execution, record until it is done."""
    from roboturb_ik.joint_files import read_csv
    rec = job.recorder
    coll = read_csv(job.work / 'ik_collision' / 'layer_1.csv')
    duration = float(coll['t'][-1])
    # the IK's tool pose from the driver's joint states says the IK's reader is matched: Fast
    # DDS held the driver's /joint_states writer for 330-665 ms when that match came late,
    # 1-2 s after the driver's start; it comes before the arm is commanded
    job.spin_until(lambda: len(rec.poses) > 0, 60, "the IK's tool pose of the driver's "
                   'joint states')
    move_to_start(job, np.array([coll[f'q_{k}'][0] for k in range(1, 8)]))
    progress(55, f'executing layer 1 ({duration:.0f} s of motion at time scale '
                 f'{job.time_scale:g})')
    rec.joint_states.clear()
    job.exec_start = rec.record_from = time.time()
    rec.recording = True
    started = time.monotonic()
    sim_start = rec.number('joint_driver', 'sim_time_s', 0.0)
    before = rec.value('joint_driver', 'last_error')
    ok, message = rec.trigger('/ik/execute', job.spin_until, 30)
    if not ok:
        raise JobFailed(f'/ik/execute: {message}')
    wait_accepted(job, before, 'layer 1')
    last, wall_limit = -1.0, 3.0 * duration / job.time_scale + 120.0
    while rec.value('joint_driver', 'state') == 'executing':
        job.step()
        done = rec.number('joint_driver', 'sim_time_s', sim_start) - sim_start
        pct = 55 + 20 * min(done / duration, 1.0)
        if pct - last >= 5:
            progress(pct, f'executing layer 1: {min(done, duration):.0f} / {duration:.0f} s '
                          f'(real-time factor {rec.value("joint_driver", "real_time_factor")})')
            last = pct
        if time.monotonic() - started > wall_limit:
            raise JobFailed(f'the driver did not finish the trajectory in {wall_limit:.0f} s')
    job.spin_for(0.5)
    rec.recording = False
    job.exec_end = time.time()
    if rec.value('joint_driver', 'state') != 'idle':
        raise JobFailed(f'the driver faulted: {rec.value("joint_driver", "_message")}')


STAGES = (('measure_and_plan_s', stage_plan), ('ik_free_s', stage_ik_free),
          ('ik_collision_s', stage_ik_scene), ('execute_s', stage_execute),
          ('contact_s', stage_contact))


def run(out: Path, time_scale: float, domain: Optional[int],
        scene_file: Optional[str] = None, contact: bool = True,
        config: JobConfig = CONFIGS['channel'], chapter7: bool = True) -> dict:
    """Run every stage and write the report to ``out`` (replaced atomically); the summary.

    With the channel (``config`` 'channel') and ``chapter7``, the thesis's chapter-7 experiment
    runs beside it from the start (:func:`start_chapter7`) into ``out/chapter7``, and the
    summary sets its figures beside the thesis's (:mod:`roboturb_bringup.thesis`). The report's
    figures are drawn in worker processes (:class:`figures.Drawing`) while the job goes on;
    ``out`` appears once they are written.
    """
    from .figures import Drawing
    t0 = time.monotonic()
    parent = out.parent if out.parent.exists() else None
    work = Path(tempfile.mkdtemp(prefix='.main_job.', dir=parent))
    aside = start_chapter7(work, time_scale) if chapter7 and config.name == 'channel' else None
    drawing = Drawing()
    try:
        summary = _run(work, time_scale, domain, scene_file, contact, config, drawing)
        if aside is not None:
            walls = summary['stage_wall_s']
            summary['chapter7'], walls['chapter7_wait_s'] = end_chapter7(aside, work)
            walls['total_s'] = time.monotonic() - t0
            (work / 'summary.json').write_text(json.dumps(summary, indent=2, default=float))
        drawing.wait()
    finally:
        if aside is not None:
            aside.stop()
        drawing.close()
    replace_dir_atomic(work, out)
    progress(100, f'done: {out}')
    return summary


def start_chapter7(work: Path, time_scale: float) -> NodeProcess:
    """The chapter-7 job (``main_job --config chapter7``) started beside this one into
    ``work/chapter7``: its own process (its output copied here with a ``[chapter7]`` prefix,
    logged to ``work/logs/chapter7.log``), its nodes in a domain it leases; it ends with this
    process, killed or not.
    """
    env = dict(os.environ, PYTHONUNBUFFERED='1', **{PARENT_PID_ENV: str(os.getpid())})
    env.pop('ROS_DOMAIN_ID', None)
    (work / 'logs').mkdir(parents=True, exist_ok=True)
    progress(0, "the thesis's chapter-7 experiment (seed 001 §7.2-7.3) starts beside this job, "
                'a job of its own in chapter7/')
    return NodeProcess.ros_run('roboturb_bringup', 'main_job', env, work / 'logs',
                               ['--out', str(work / 'chapter7'), '--time-scale', f'{time_scale:g}',
                                '--config', 'chapter7'], name='chapter7', echo=True)


def end_chapter7(aside: NodeProcess, work: Path, timeout: float = 600.0) -> tuple:
    """Wait for the chapter-7 job: (its figures beside the thesis's, the wall seconds waited
    for it); :class:`JobFailed` with its log's end if it failed.
    """
    from .thesis import chapter7_beside_the_thesis
    ts = time.monotonic()
    progress(97, 'waiting for the chapter-7 job')
    try:
        rc = aside.wait(timeout)
    except TimeoutError:
        raise JobFailed(f'the chapter-7 job did not end in {timeout:.0f} s; log: '
                        f'{aside.log_path}') from None
    if rc != 0:
        raise JobFailed(f'the chapter-7 job failed (exit {rc}):\n{aside.output()[-3000:]}')
    ch7 = json.loads((work / 'chapter7' / 'summary.json').read_text())
    return chapter7_beside_the_thesis(ch7), time.monotonic() - ts


def _run(work: Path, time_scale: float, domain: Optional[int], scene_file: Optional[str],
         contact: bool, config: JobConfig, drawing) -> dict:
    """The stages in one graph, the report written into ``work``: the summary."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from .bag import BagWriter
    from .graph_tap import GraphTap
    from .recorder import Recorder
    from .report import write_report
    t0 = time.monotonic()
    with Launcher(work / 'logs', domain) as launcher:
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=launcher.domain_id)
        rec = Recorder(context=ctx)
        bag = BagWriter(work / 'roboturb.mcap')
        GraphTap(rec, bag)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(rec)
        try:
            job = Job(work, time_scale, launcher, rec,
                      lambda s: ex.spin_once(timeout_sec=s),
                      scene_file or share_file('roboturb_description', config.scene),
                      config=config, drawing=drawing)
            for name, stage in STAGES:
                if stage is stage_contact and not (contact and config.contact):
                    continue
                ts = time.monotonic()
                stage(job)
                job.stage_s[name] = time.monotonic() - ts
            progress(96, 'writing the report')
            summary = write_report(job)
            summary['stage_wall_s']['total_s'] = time.monotonic() - t0
            (work / 'summary.json').write_text(json.dumps(summary, indent=2, default=float))
        finally:
            ex.shutdown()
            bag.close()
            rec.destroy_node()
            rclpy.try_shutdown(context=ctx)
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--out', default='out', help='output folder (replaced atomically)')
    ap.add_argument('--time-scale', type=float, default=10.0,
                    help='simulated seconds per wall second for the execution')
    ap.add_argument('--domain', type=int, default=None, help='ROS_DOMAIN_ID (default: a free one)')
    ap.add_argument('--scene', default=None, help='scene file (default: the installed one)')
    ap.add_argument('--no-contact', action='store_true',
                    help='skip the passes in contact with the blade (about 40 s)')
    ap.add_argument('--config', choices=sorted(CONFIGS), default='channel',
                    help="'channel' (the default turbine channel, then the thesis's chapter-7 "
                         "experiment in chapter7/) or 'chapter7' (the thesis's experiment of "
                         '§7.2-7.3 alone)')
    ap.add_argument('--no-chapter7', action='store_true',
                    help="skip the channel job's chapter-7 stage (about 40 s)")
    a = ap.parse_args(argv)
    try:
        # SIGTERM (kill, timeout) ends the job as Ctrl-C does: its nodes are stopped, none is
        # left running in a domain whose lease the job gives back (rclpy's handler calls this
        # one); from here on, even during the imports below, it ends in "interrupted"
        signal.signal(signal.SIGTERM, _interrupt)
        from roboturb_msgs_py.node_tools import end_with_the_launcher
        end_with_the_launcher()       # the chapter-7 job beside a channel's ends with it
        run(Path(a.out).resolve(), a.time_scale, a.domain, a.scene, not a.no_contact,
            CONFIGS[a.config], not a.no_chapter7)
    except JobFailed as e:
        print(f'[main_job] FAILED: {e}', file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        print('[main_job] interrupted', file=sys.stderr)
        return 130
    return 0


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f'signal {signum}')


if __name__ == '__main__':
    sys.exit(main())
