"""Organizing an unorganized scan into the planner grid: 5 M points (target under 5 s).

Usage: source scripts/env.sh && python bench/bench_scans.py
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'roboturb_sim' / 'test'))
from test_scans import scan  # noqa: E402

from roboturb_sim.organize import OrganizeSettings, organize  # noqa: E402
from roboturb_sim.scan_files import read_cloud, write_ply  # noqa: E402


def main() -> None:
    for n in (500_000, 5_000_000):
        P, outliers = scan(n=int(n / 0.75), extent=(0.16, 0.085))
        runs = []
        for _ in range(3):
            t0 = time.perf_counter()
            o = organize(P, OrganizeSettings(spacing=0.005))
            runs.append(time.perf_counter() - t0)
        print(f'organize {len(P):>9} points -> {o.grid.shape[0]} x {o.grid.shape[1]} grid: '
              f'best {min(runs):.2f} s, median {np.median(runs):.2f} s '
              f'({o.outliers_removed} outliers removed of {outliers} made)')
    path = Path('/tmp/roboturb_bench_scan.ply')
    write_ply(path, P)
    t0 = time.perf_counter()
    read_cloud(path)
    print(f'read binary PLY of {len(P)} points: {time.perf_counter() - t0:.2f} s')
    path.unlink()


if __name__ == '__main__':
    main()
