"""Peer IK solvers for bench_ik.py: Pinocchio's closed-loop IK (CLIK) on the same 7-row task
as the Davies solver (the torch pose and the rail), at the same tolerance: from Python, and the
same loop in C++ (peers_ik_clik.cpp, compiled here against the pin wheel's headers and
libraries with the cmeel-eigen headers and the system's g++).

Bench-only: Pinocchio comes from `pip install -r requirements-bench.txt` and is never a runtime
dependency.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np

_CPP = Path(__file__).with_name('peers_ik_clik.cpp')
# the compile definitions of the wheel's pinocchio CMake targets, less its explicit template
# instantiation: every template is compiled here for this CPU (-march=native, as numba does);
# calling into the wheel's library, built for a generic x86-64, mixes Eigen's alignments
_DEFINES = ['-DBOOST_MPL_LIMIT_LIST_SIZE=30', '-DBOOST_MPL_LIMIT_VECTOR_SIZE=30',
            '-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS', '-DBOOST_FUSION_INVOKE_MAX_ARITY=12']


def pinocchio_clik(model, poses: np.ndarray, rail: np.ndarray, q_start: np.ndarray,
                   tol: float = 1e-10, max_iter: int = 20) -> Optional[dict]:
    """Newton CLIK per waypoint with Pinocchio (frame Jacobian, log6 error, 7x7 solve).

    The task has 7 rows, as the Davies solver's: the torch-tip pose (6, local frame) and the
    rail joint at ``rail`` (N,) (the Davies solution's rail, so both solve the same problem).
    Each waypoint starts from the last one's solution and iterates until the position and the
    orientation errors are both <= tol (the Davies closure tolerance). Returns per-waypoint
    times (ns), iterations and the joints, or None without Pinocchio.
    """
    try:
        import pinocchio as pin
    except ImportError:
        return None
    from roboturb_description.urdf import urdf_from_model
    pm = pin.buildModelFromXML(urdf_from_model(model))
    data = pm.createData()
    tip = pm.getFrameId('torch_tip')
    q = np.array(q_start, dtype=float)
    J7 = np.zeros((7, 7))
    J7[6, 0] = 1.0
    err = np.zeros(7)
    targets = [pin.SE3(T[:3, :3], T[:3, 3]) for T in poses]
    ns = np.empty(len(poses), dtype=np.int64)
    its = np.empty(len(poses), dtype=np.int64)
    qs = np.empty((len(poses), 7))
    clock = time.perf_counter_ns
    for i, target in enumerate(targets):
        t0 = clock()
        for it in range(max_iter + 1):  # noqa: B007 - the count is read after the loop
            pin.framesForwardKinematics(pm, data, q)
            err[:6] = pin.log6(target.actInv(data.oMf[tip])).vector
            err[6] = q[0] - rail[i]
            if max(np.linalg.norm(err[:3]), np.linalg.norm(err[3:6])) <= tol and \
                    abs(err[6]) <= tol:
                break
            J7[:6] = pin.computeFrameJacobian(pm, data, q, tip, pin.LOCAL)
            q = q - np.linalg.solve(J7, err)
        ns[i] = clock() - t0
        its[i] = it
        qs[i] = q
    return {'ns': ns, 'iterations': its, 'q': qs}


def _clik_binary() -> Optional[Path]:
    """peers_ik_clik built once per source (cached under ~/.cache/roboturb_bench; ~45 s), or
    None when pin, the Eigen headers (cmeel-eigen) or g++ are missing.
    """
    try:
        import cmeel
        import pinocchio  # noqa: F401
    except ImportError:
        return None
    prefix = Path(cmeel.__file__).resolve().parent.parent / 'cmeel.prefix'   # the wheels' tree
    if shutil.which('g++') is None or not (prefix / 'include' / 'eigen3' / 'Eigen').is_dir():
        return None
    exe = Path.home() / '.cache' / 'roboturb_bench' / 'peers_ik_clik'
    cmd = ['g++', '-O3', '-march=native', '-DNDEBUG', '-std=c++17', *_DEFINES,
           f'-I{prefix / "include"}', f'-I{prefix / "include" / "eigen3"}', str(_CPP),
           '-o', '{out}', f'-L{prefix / "lib"}', '-lboost_serialization',
           f'-Wl,-rpath,{prefix / "lib"}', '-Wno-deprecated-declarations']
    key = hashlib.sha256(_CPP.read_bytes() + ' '.join(cmd).encode()).hexdigest()[:16]
    exe = exe.with_name(f'{exe.name}_{key}')
    if not exe.exists():
        exe.parent.mkdir(parents=True, exist_ok=True)
        tmp = exe.with_suffix('.tmp')
        subprocess.run([str(tmp) if c == '{out}' else c for c in cmd], check=True,
                       capture_output=True)
        tmp.rename(exe)
    return exe


def pinocchio_clik_cpp(model, poses: np.ndarray, rail: np.ndarray, q_start: np.ndarray,
                       tol: float = 1e-10, max_iter: int = 20, repeats: int = 1
                       ) -> Optional[dict]:
    """:func:`pinocchio_clik` in C++ (the same task, steps and stopping rule; -O3 -march=native,
    as numba compiles for this CPU): the fastest of ``repeats`` solves of the path, its
    per-waypoint times (ns), iterations and joints; None without pin, the Eigen headers or g++.
    """
    exe = _clik_binary()
    if exe is None:
        return None
    import pinocchio as pin

    from roboturb_description.urdf import urdf_from_model
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        pin.buildModelFromXML(urdf_from_model(model)).saveToBinary(str(d / 'model.bin'))
        np.ascontiguousarray(poses, dtype=float).tofile(d / 'poses.f64')
        np.ascontiguousarray(rail, dtype=float).tofile(d / 'rail.f64')
        np.ascontiguousarray(q_start, dtype=float).tofile(d / 'start.f64')
        np.array([tol, max_iter, repeats], dtype=float).tofile(d / 'settings.f64')
        subprocess.run([str(exe), str(d)], check=True)
        n = len(poses)
        return {'ns': np.fromfile(d / 'ns.i64', dtype=np.int64),
                'iterations': np.fromfile(d / 'iterations.i64', dtype=np.int64),
                'q': np.fromfile(d / 'q.f64').reshape(n, 7)}
