"""The seeds' studies, each as figures and CSVs (seed 000 ch. 5; seed 001 ch. 2, 3, 6, App. B;
seed 002).

    ros2 run roboturb_bringup studies [--out DIR] [name ...]

Each study writes PNGs with the seed's figure number in the title and file name and a CSV of
the plotted numbers into DIR/<name>/, and a line of its measured figures into
DIR/summary.json. No ROS graph is needed.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

from roboturb_msgs_py.files import write_text_atomic

# name -> (module, what it reproduces)
STUDIES = {
    'janus': ('janus', 'seed 000 Figs. 5.1-5.26: JANUS under gravity; eq. 3.17 vs 3.20 steps'),
    'fourbar': ('fourbar', 'seed 001 Fig. 6.4: closure error vs gain, both four-bars'),
    'redundancy': ('redundancy', 'seed 001 ch. 3 methods vs Davies on closed laps'),
    'singularities': ('singularities', 'seed 001 App. B: singularities by reciprocal screws'),
    'layers': ('layers', 'seed 001 Figs. 2.17-2.26: layers, boundaries, loops in paths'),
    'force': ('force', 'seed 002: 1-DOF impedance (eq. 1-6), hybrid control (eq. 24-29)'),
}


def run_studies(out: Path, names: Sequence[str]) -> dict:
    """Run the named studies into out/<name>/; returns {name: summary} (also summary.json)."""
    unknown = [n for n in names if n not in STUDIES]
    if unknown:
        raise ValueError(f'unknown studies {unknown}; known: {sorted(STUDIES)}')
    summary: dict = {}
    for name in names:
        module = importlib.import_module(f'{__name__}.{STUDIES[name][0]}')
        t0 = time.perf_counter()
        result = module.run(out / name)
        result['wall_s'] = time.perf_counter() - t0
        summary[name] = result
        print(f'[studies] {name}: {result["wall_s"]:.1f} s -> {out / name}', flush=True)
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
    parser.add_argument('names', nargs='*', metavar='name',
                        help=f'studies to run (default all: {" ".join(STUDIES)})')
    args = parser.parse_args(argv)
    try:
        run_studies(args.out, args.names or list(STUDIES))
    except (ValueError, OSError) as e:
        print(f'studies: {e}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
