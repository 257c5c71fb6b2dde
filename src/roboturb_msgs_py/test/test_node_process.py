"""NodeProcess.stop and stop_all: a process stopped while it still imports its modules (no
signal handler of its own yet) ends without a traceback in its output, within the first
signal's wait; a graph's processes are stopped together."""

import time

from roboturb_msgs_py.processes import NodeProcess, stop_all

# a module-level wait stands for a node's imports: Python's own SIGINT handler is in place
# (KeyboardInterrupt), the node's handlers are not
_STARTING = '''
import time
time.sleep(30)
'''


def test_a_process_stopped_while_it_imports_ends_without_a_traceback(tmp_path):
    script = tmp_path / 'starting.py'
    script.write_text(_STARTING)
    p = NodeProcess.script(script, {'PATH': '/usr/bin:/bin'}, tmp_path)
    time.sleep(0.5)                              # the interpreter is up, in the module's wait
    assert p.alive()
    t0 = time.monotonic()
    rc = p.stop(timeout=5.0)
    assert time.monotonic() - t0 < 4.0
    assert rc is not None and rc < 0, rc         # ended by the signal's default action
    assert 'Traceback' not in p.output() and 'KeyboardInterrupt' not in p.output(), p.output()


# a process that takes a second to end on SIGTERM, as a node finishing its work does
_SLOW_TO_END = '''
import signal, sys, time
signal.signal(signal.SIGTERM, lambda *_: (time.sleep(1.0), sys.exit(0)))
print('ready', flush=True)
time.sleep(30)
'''


def test_a_graph_is_stopped_together_in_the_time_of_its_slowest_process(tmp_path):
    script = tmp_path / 'slow.py'
    script.write_text(_SLOW_TO_END)
    procs = [NodeProcess.script(script, {'PATH': '/usr/bin:/bin'}, tmp_path, name=f'slow_{i}')
             for i in range(3)]
    deadline = time.monotonic() + 10
    while not all('ready' in p.output() for p in procs) and time.monotonic() < deadline:
        time.sleep(0.05)
    t0 = time.monotonic()
    assert stop_all(procs) == [0, 0, 0]
    assert 0.9 < time.monotonic() - t0 < 2.5         # one second, not three in turn
