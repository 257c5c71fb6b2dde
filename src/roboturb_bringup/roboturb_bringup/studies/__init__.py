"""The seeds' studies, each as figures and CSVs (seed 000 ch. 5; seed 001 ch. 2, 3, 6, App. B;
seed 002).

    ros2 run roboturb_bringup studies [--out DIR] [--jobs N] [name ...]

Each study writes PNGs with the seed's figure number in the title and file name and a CSV of
the plotted numbers into DIR/<name>/, and a line of its measured figures into
DIR/summary.json. No ROS graph is needed.
"""

from __future__ import annotations

import argparse
import importlib
import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Optional, Sequence

from roboturb_msgs_py.files import write_text_atomic

# name -> (module, what it reproduces); the longest first, as the workers take them in this
# order (here bent_torch 31 s, force 25 s, the others 5-10 s)
STUDIES = {
    'bent_torch': ('bent_torch', 'a torch bent off joint 7 in the default channel: where two '
                   'walls need the collision chain at once (issue 25)'),
    'force': ('force', 'seed 002: 1-DOF impedance (eq. 1-6), hybrid control (eq. 24-29)'),
    'redundancy': ('redundancy', 'seed 001 ch. 3 methods vs Davies on closed laps'),
    'fourbar': ('fourbar', 'seed 001 Fig. 6.4: closure error vs gain, both four-bars'),
    'janus': ('janus', 'seed 000 Figs. 5.1-5.26: JANUS under gravity; eq. 3.17 vs 3.20 steps'),
    'layers': ('layers', 'seed 001 Figs. 2.17-2.26: layers, boundaries, loops in paths'),
    'singularities': ('singularities', 'seed 001 App. B: singularities by reciprocal screws'),
}


def _run_one(name: str, out: Path) -> dict:
    """One study into out/<name>/ (in a worker process): its summary with its wall time."""
    module = importlib.import_module(f'{__name__}.{STUDIES[name][0]}')
    t0 = time.perf_counter()
    result = module.run(out / name)
    result['wall_s'] = time.perf_counter() - t0
    return result


def run_studies(out: Path, names: Sequence[str], jobs: int = 1) -> dict:
    """Run the named studies into out/<name>/, ``jobs`` at a time (each in a process of its
    own when more than one); returns {name: summary} (also summary.json).
    """
    unknown = [n for n in names if n not in STUDIES]
    if unknown:
        raise ValueError(f'unknown studies {unknown}; known: {sorted(STUDIES)}')
    if jobs < 1:
        raise ValueError(f'jobs must be 1 or more, not {jobs}')
    summary: dict = {}

    def done(name: str, result: dict) -> None:
        summary[name] = result
        print(f'[studies] {name}: {result["wall_s"]:.1f} s -> {out / name}', flush=True)

    if jobs == 1 or len(names) == 1:
        for name in names:
            done(name, _run_one(name, out))
    else:
        # spawned, not forked: a worker starts from a clean interpreter
        context = multiprocessing.get_context('spawn')
        with ProcessPoolExecutor(min(jobs, len(names)), mp_context=context) as pool:
            futures = {pool.submit(_run_one, name, out): name for name in names}
            for future in as_completed(futures):
                done(futures[future], future.result())
        summary = {name: summary[name] for name in names}
    path = out / 'summary.json'
    old = json.loads(path.read_text()) if path.exists() else {}
    old.update(summary)
    write_text_atomic(path, json.dumps(old, indent=1, default=float) + '\n')
    return summary


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        prog='studies', description=__doc__.split('\n\n')[0],
        epilog='studies: ' + '; '.join(f'{k}: {v[1]}' for k, v in STUDIES.items()))
    parser.add_argument('--out', type=Path, default=Path('out/studies'),
                        help='folder to write into (default out/studies)')
    parser.add_argument('--jobs', type=int, default=min(2, os.cpu_count() or 1),
                        help='studies run at once, each in a process (default: 2, or 1 on '
                             'one core)')
    parser.add_argument('names', nargs='*', metavar='name',
                        help=f'studies to run (default all: {" ".join(STUDIES)})')
    args = parser.parse_args(argv)
    try:
        run_studies(args.out, args.names or list(STUDIES), args.jobs)
    except (ValueError, OSError) as e:
        print(f'studies: {e}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
