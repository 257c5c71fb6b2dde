"""entry.quiet_entry: a SIGINT while an executable's modules load ends it at once, exit code 0,
nothing printed; once they are loaded, Ctrl-C is Python's KeyboardInterrupt again (which
rclpy.init then takes over)."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

SLOW_MODULE = '''
import sys, time
from pathlib import Path
Path(sys.argv[1]).write_text('importing')
time.sleep(float(sys.argv[2]))

def main():
    Path(sys.argv[1]).write_text('running')
    try:
        time.sleep(20)
    except KeyboardInterrupt:
        print('main interrupted')
        return 3
'''


def _start(tmp_path: Path, import_seconds: float) -> tuple[subprocess.Popen, Path]:
    (tmp_path / 'slow_module.py').write_text(textwrap.dedent(SLOW_MODULE))
    marker = tmp_path / 'marker'
    script = ('import sys; from roboturb_msgs_py.entry import quiet_entry; '
              "sys.exit(quiet_entry('slow_module')())")
    env = dict(os.environ, PYTHONPATH=f'{tmp_path}{os.pathsep}{os.environ.get("PYTHONPATH", "")}')
    proc = subprocess.Popen([sys.executable, '-c', script, str(marker), str(import_seconds)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    return proc, marker


def _wait_for(marker: Path, text: str) -> None:
    deadline = time.monotonic() + 20
    while not (marker.exists() and marker.read_text() == text):
        assert time.monotonic() < deadline, f'the child never wrote {text!r}'
        time.sleep(0.01)


def test_a_sigint_during_the_imports_ends_the_process_silently_at_once(tmp_path):
    proc, marker = _start(tmp_path, 20.0)
    _wait_for(marker, 'importing')
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=10)
    assert time.monotonic() - t0 < 2.0
    assert proc.returncode == 0
    assert out == ''                 # Python's own handler prints a KeyboardInterrupt traceback


def test_once_loaded_a_sigint_is_a_keyboard_interrupt_in_main(tmp_path):
    proc, marker = _start(tmp_path, 0.0)
    _wait_for(marker, 'running')
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=10)
    assert (proc.returncode, out.strip()) == (3, 'main interrupted')
