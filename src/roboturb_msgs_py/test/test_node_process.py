"""NodeProcess.stop: a process stopped while it still imports its modules (no signal handler
of its own yet) ends without a traceback in its output, and within the first signal's wait."""

import time

from roboturb_msgs_py.processes import NodeProcess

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
