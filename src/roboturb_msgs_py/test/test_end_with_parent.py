"""end_with_parent: a child ends when its parent dies, also when the parent died while the
child was still starting (before it asked the kernel to be told)."""

import os
import subprocess
import sys
import time

import pytest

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


def _alive(pid: int) -> bool:
    try:
        return open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='prctl is Linux only')
@pytest.mark.parametrize('delay, life', [(0.0, 2.0), (1.0, 0.0)])
def test_a_child_ends_with_its_parent_even_one_that_died_before_the_child_asked(delay, life):
    parent = subprocess.Popen([sys.executable, '-c', _PARENT, _CHILD, str(delay), str(life)],
                              stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.wait(10)
    assert _alive(child) or life > delay
    deadline = time.monotonic() + delay + 10
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    alive = _alive(child)
    if alive:
        os.kill(child, 9)
    assert not alive, f'the child outlived its parent by {delay + 10:.0f} s'
