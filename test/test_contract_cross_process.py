"""A latched grid crosses processes over Fast DDS to a late joiner, bit-exactly (issue 2)."""

import time
from pathlib import Path

import numpy as np

TOOLS = Path(__file__).parent / 'tools'


def test_late_joiner_receives_latched_grid(graph, tmp_path):
    import sys
    sys.path.insert(0, str(TOOLS))
    from grid_peer import make_grid

    publisher = graph.script(TOOLS / 'grid_peer.py', ['publish', '200', '100', '11'])
    deadline = time.monotonic() + 30
    while 'published' not in publisher.output():
        assert publisher.alive(), publisher.output()
        assert time.monotonic() < deadline, 'publisher did not start'
        time.sleep(0.1)
    out = tmp_path / 'received.npy'
    receiver = graph.script(TOOLS / 'grid_peer.py', ['receive', str(out), '20'])
    assert receiver.wait(timeout=40) == 0, receiver.output()
    received = np.load(out)
    expected = make_grid(200, 100, 11)
    assert received.shape == (200, 100, 3)
    assert np.array_equal(np.isnan(received), np.isnan(expected))
    assert np.isnan(expected).any()
    assert received.tobytes() == expected.tobytes()
