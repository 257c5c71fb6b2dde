"""The nodes' parameter files, generated from their settings dataclasses (one declaration per
parameter: default, description, range).

    python -m roboturb_bringup.config_files [--check]     # from the workspace root
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from roboturb_msgs_py.files import write_text_atomic
from roboturb_msgs_py.params import specs_of, yaml_defaults

# the source tree: $ROBOTURB_SRC or ./src (run from the workspace root)
ROOT = Path(os.environ.get("ROBOTURB_SRC", Path.cwd() / "src"))


def config_files() -> dict[Path, str]:
    """{source path of the config file: its text}."""
    from roboturb_ik.ik_node import IKSettings
    from roboturb_planner.planner_node import PlannerSettings
    from roboturb_sim.joint_driver_node import JointDriverSettings
    from roboturb_sim.surface_measurement_node import SurfaceMeasurementSettings
    table = (
        ('roboturb_sim', 'surface_measurement', SurfaceMeasurementSettings,
         'surface_measurement node: the simulated laser scanner (default blade or a grid file).'),
        ('roboturb_planner', 'planner', PlannerSettings,
         'planner node: weld planning (seed 001, chapter 2, Algorithm 1, §7.2).'),
        ('roboturb_ik', 'ik', IKSettings,
         'ik node: Davies method with virtual chains (seed 001, chapters 4-7).'),
        ('roboturb_sim', 'joint_driver', JointDriverSettings,
         'joint_driver node: the simulated PXI controller (seed 000).'),
    )
    return {ROOT / package / 'config' / f'{node}.yaml': yaml_defaults(node, specs_of(cls), title)
            for package, node, cls, title in table}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    stale = []
    for path, text in config_files().items():
        if path.exists() and path.read_text() == text:
            continue
        if '--check' in argv:
            stale.append(str(path))
        else:
            write_text_atomic(path, text)
            print(f'wrote {path}')
    if stale:
        print('stale (run python -m roboturb_bringup.config_files):', *stale, sep='\n  ')
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
