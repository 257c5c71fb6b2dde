"""Encode + decode time of the contract's PointCloud2 converters (issue 2 benchmark).

source scripts/env.sh && python bench/bench_contract.py
"""

import statistics
import time

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from roboturb_msgs_py import cloud_to_grid, cloud_to_plan, empty_plan, grid_to_cloud, plan_to_cloud


def timed_interleaved(cases: dict, repeats: int = 40) -> dict[str, tuple[float, float]]:
    """(median, min) ms of each case, the cases run in turn so that they share the machine's
    state (this VM's speed drifts between runs).
    """
    samples: dict[str, list[float]] = {label: [] for label in cases}
    for fn in cases.values():
        fn()   # load the compiled kernels from their cache
    for _ in range(repeats):
        for label, fn in cases.items():
            t0 = time.perf_counter()
            fn()
            samples[label].append(time.perf_counter() - t0)
    return {label: (statistics.median(s) * 1e3, min(s) * 1e3) for label, s in samples.items()}


def main() -> None:
    rng = np.random.default_rng(0)
    header = Header(frame_id='roboturb_base')
    grid = rng.normal(size=(1000, 1000, 3)).astype(np.float32)
    grid[rng.random((1000, 1000)) < 0.01] = np.nan
    plan = empty_plan(100_000)
    for name in ('x', 'y', 'z', 'nx', 'ny', 'nz', 'tx', 'ty', 'tz'):
        plan[name] = rng.normal(size=plan.size)
    plan['t'] = np.cumsum(rng.uniform(0.01, 0.1, plan.size))
    def baseline():
        # the least a round trip can do: the bytes into the message, a frombuffer view out
        # (what sensor_msgs_py does), no validation, no NaN handling
        msg = PointCloud2(header=header, height=1000, width=1000, point_step=12,
                          row_step=12000, is_dense=False,
                          fields=[PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32,
                                             count=1) for i, n in enumerate('xyz')])
        msg.data = grid.tobytes()
        return np.frombuffer(msg.data, dtype='<f4').reshape(1000, 1000, 3)
    # the two grid cases in turn (they share the machine's state); the plan case apart: its
    # 100 000-point allocations between them evicted the caches of whichever ran next
    grid_cases = {
        'grid 1000x1000 encode+decode': lambda: cloud_to_grid(grid_to_cloud(grid, header)),
        'grid baseline (bytes in, view out)': baseline,
    }
    times = timed_interleaved(grid_cases)
    times |= timed_interleaved(
        {'plan 100000 points encode+decode': lambda: cloud_to_plan(plan_to_cloud(plan, header))},
        15)
    print(f'{"case":36s} {"median ms":>10s} {"min ms":>8s}')
    for label, (med, best) in times.items():
        print(f'{label:36s} {med:10.2f} {best:8.2f}')
    ratio = (times['grid 1000x1000 encode+decode'][0]
             / times['grid baseline (bytes in, view out)'][0])
    print(f'grid round trip / baseline: {ratio:.2f}x')


if __name__ == '__main__':
    main()
