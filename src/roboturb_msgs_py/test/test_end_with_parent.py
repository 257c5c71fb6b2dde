"""end_with_parent: a child ends when its parent dies, also when the parent died while the
child was still starting (before it asked the kernel to be told), and also when the SIGTERM it
is sent is lost (its own watch ends it)."""

import os
import subprocess
import sys
import time

import pytest

from roboturb_msgs_py.processes import process_alive as _alive

# the parent starts the child, then exits after ``life`` s; the child asks to end with it after
# ``delay`` s: before the parent's end (the kernel's signal) or after it (the call's own check)
_PARENT = '''
import os, subprocess, sys, time
child = subprocess.Popen([sys.executable, '-c', sys.argv[1], str(os.getpid()), sys.argv[2]])
print(child.pid, flush=True)
time.sleep(float(sys.argv[3]))
'''
_CHILD = '''
import sys, time
time.sleep(float(sys.argv[2]))
from roboturb_msgs_py.processes import end_with_parent
end_with_parent(int(sys.argv[1]))
time.sleep(60)
'''
# a child whose SIGTERM goes nowhere (ignored after it asked): only the watch's exit ends it
_DEAF_CHILD = '''
import signal, sys, time
from roboturb_msgs_py.processes import end_with_parent
end_with_parent(int(sys.argv[1]), grace=1.0)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
time.sleep(60)
'''


def _ends_with_its_parent(child_code: str, delay: float, life: float, within: float) -> float:
    """Start a parent that starts ``child_code`` and lives ``life`` s; the seconds the child
    outlived its parent (it is killed, and the test fails, after ``within`` s)."""
    parent = subprocess.Popen([sys.executable, '-c', _PARENT, child_code, str(delay), str(life)],
                              stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.wait(10)
    t0 = time.monotonic()
    assert _alive(child) or life > delay
    while _alive(child) and time.monotonic() < t0 + within:
        time.sleep(0.05)
    alive = _alive(child)
    if alive:
        os.kill(child, 9)
    assert not alive, f'the child outlived its parent by {within:.0f} s'
    return time.monotonic() - t0


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='prctl is Linux only')
@pytest.mark.parametrize('delay, life', [(0.0, 2.0), (1.0, 0.0)])
def test_a_child_ends_with_its_parent_even_one_that_died_before_the_child_asked(delay, life):
    _ends_with_its_parent(_CHILD, delay, life, delay + 10)


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='prctl is Linux only')
def test_a_child_whose_sigterm_is_lost_ends_by_its_own_watch():
    """The kernel's SIGTERM and the watch's go nowhere: the watch ends the process after its
    grace (1 s here) plus at most one period (0.5 s) of watching."""
    outlived = _ends_with_its_parent(_DEAF_CHILD, 0.0, 1.0, 10.0)
    assert outlived < 1.0 + 0.5 + 1.5        # 1.5 s for a busy machine
