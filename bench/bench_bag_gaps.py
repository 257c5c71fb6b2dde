"""The driver's /joint_states gaps in a recorded run (the main job's out/roboturb.mcap by
default): the largest gaps between consecutive publisher stamps and when they happened.

    bash scripts/run.sh && python bench/bench_bag_gaps.py [out/roboturb.mcap]
"""

import sys

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def stamps(path: str) -> np.ndarray:
    out = []
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, msg in reader.iter_decoded_messages(topics=['/joint_states']):
            out.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
    return np.array(out)


def main() -> None:
    t = stamps(sys.argv[1] if len(sys.argv) > 1 else 'out/roboturb.mcap')
    gaps = np.diff(t)
    worst = np.argsort(gaps)[::-1][:5]
    print(f'{len(t)} joint states over {t[-1] - t[0]:.1f} s; largest gaps (ms at s):',
          ', '.join(f'{gaps[k] * 1e3:.1f} at {t[k] - t[0]:.2f}' for k in worst))


if __name__ == '__main__':
    main()
