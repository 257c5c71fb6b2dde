"""Start ROS 2 nodes as separate OS processes in an isolated ROS_DOMAIN_ID, and tear them down.

Used by the graph launcher (the role of `ros2 launch`, which the wheels lack) and by the
cross-process tests: each run leases a domain id no other run on this machine holds, via an
exclusive lock file, so parallel runs and a running demo never cross-talk. No ROS imports.
"""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional, Sequence

# Domain ids 0..101 keep Fast DDS's default port mapping valid; 0 is left to interactive use.
DOMAIN_RANGE = range(30, 100)
LOCK_DIR = Path(tempfile.gettempdir()) / 'roboturb_domains'


class DomainLease:
    """Hold an exclusive lock on one ROS_DOMAIN_ID while the context is open.

    Successive leases of a process take successive ids: a domain just released may still hold
    the previous run's participants for their lease time (Fast DDS keeps a participant it has
    not heard leave for up to its lease duration), and a new graph beside them saw pauses.
    """

    _leases = 0

    def __init__(self) -> None:
        self.domain_id: Optional[int] = None
        self._fd: Optional[int] = None

    def __enter__(self) -> 'DomainLease':
        LOCK_DIR.mkdir(parents=True, exist_ok=True)
        start = (os.getpid() + DomainLease._leases) % len(DOMAIN_RANGE)
        DomainLease._leases += 1
        for k in range(len(DOMAIN_RANGE)):
            candidate = DOMAIN_RANGE[(start + k) % len(DOMAIN_RANGE)]
            fd = os.open(LOCK_DIR / f'{candidate}.lock', os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            self.domain_id, self._fd = candidate, fd
            return self
        raise RuntimeError(f'no free ROS_DOMAIN_ID in {DOMAIN_RANGE}')

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


# set by ros_env to the launching process's pid: a node started so ends when that process does
# (node_tools.run_node), even when it is killed and cannot stop its nodes
PARENT_PID_ENV = 'ROBOTURB_PARENT_PID'


def end_with_parent(parent_pid: int, grace: float = 10.0) -> None:
    """This process gets SIGTERM when its parent ``parent_pid`` dies, killed or not (Linux
    prctl PR_SET_PDEATHSIG; nothing elsewhere). The parent is the thread that started it: start
    children from a thread that lives as long as they should. A parent that died before this
    call (the child still starting) is seen after it, and the SIGTERM is sent at once.

    A daemon thread also watches the parent every 0.5 s: once this process is another's child
    (the parent gone) it sends SIGTERM itself, and ends the process (exit status 1) if it still
    runs ``grace`` s later. A node that outlived its killed launcher, spinning in a domain whose
    lease had ended, was seen once: whatever lost the kernel's signal, the orphan ends.
    """
    if not sys.platform.startswith('linux'):
        return
    import ctypes
    import threading
    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0)
    # the watch's first look is at once: a parent already gone gets its SIGTERM now
    threading.Thread(target=_watch_parent, args=(parent_pid, grace), daemon=True,
                     name='end_with_parent').start()


def _watch_parent(parent_pid: int, grace: float, period: float = 0.5) -> None:
    """:func:`end_with_parent`'s watch: SIGTERM once the parent is gone, exit after ``grace``."""
    while os.getppid() == parent_pid:
        time.sleep(period)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(grace)
    os._exit(1)


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, dead and not yet reaped, does not)."""
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


def ros_env(domain_id: int, extra: Optional[dict] = None) -> dict:
    """The current environment with an isolated domain and discovery kept on this host; the
    nodes started with it end with this process (:data:`PARENT_PID_ENV`).
    """
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env[PARENT_PID_ENV] = str(os.getpid())
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    env.update(extra or {})
    return env


def find_executable(package: str, executable: str) -> str:
    """Path of an installed executable, `<prefix>/lib/<package>/<executable>` (as ros2 run)."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'lib' / package / executable
        if prefix and candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    raise FileNotFoundError(f'{package}/{executable} not found on AMENT_PREFIX_PATH '
                            '(source scripts/env.sh after scripts/setup.sh)')


class NodeProcess:
    """One node (or tool script) in its own process, output captured to a log file (and, with
    ``echo``, copied to this process's stdout with a ``[name]`` prefix).
    """

    def __init__(self, name: str, argv: Sequence[str], env: dict, log_dir: Path,
                 echo: bool = False) -> None:
        self.name = name
        self.log_path = Path(log_dir) / f'{name}.log'
        self._log = open(self.log_path, 'wb')
        self.proc = subprocess.Popen(list(argv), env=env, stdout=subprocess.PIPE if echo
                                     else self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        if echo:
            import threading
            threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in iter(self.proc.stdout.readline, b''):
            self._log.write(line)
            self._log.flush()
            sys.stdout.write(f'[{self.name}] {line.decode(errors="replace")}')
            sys.stdout.flush()

    @classmethod
    def ros_run(cls, package: str, executable: str, env: dict, log_dir: Path,
                args: Sequence[str] = (), name: Optional[str] = None,
                echo: bool = False) -> 'NodeProcess':
        """Start an installed executable as `ros2 run package executable args` would."""
        return cls(name or executable, [find_executable(package, executable), *args], env,
                   log_dir, echo)

    @classmethod
    def script(cls, path: Path, env: dict, log_dir: Path, args: Sequence[str] = (),
               name: Optional[str] = None) -> 'NodeProcess':
        """Start a Python script with this interpreter."""
        return cls(name or Path(path).stem, [sys.executable, str(path), *args], env, log_dir)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def wait(self, timeout: float) -> int:
        """Wait for exit; raise TimeoutError (with the log) if still running after timeout s."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise TimeoutError(f'{self.name} still running after {timeout} s:\n'
                               f'{self.output()}') from None

    def stop(self, timeout: float = 5.0) -> Optional[int]:
        """:func:`stop_all` of this process alone: its exit status."""
        return stop_all([self], timeout)[0]

    def close_log(self) -> None:
        try:
            self._log.close()
        except ValueError:
            pass

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')


def stop_all(procs: Sequence[NodeProcess], timeout: float = 5.0) -> list[Optional[int]]:
    """Stop processes together: SIGTERM to each one's group, then SIGINT, then SIGKILL to those
    still running ``timeout`` s after the last signal; their exit statuses.

    SIGTERM first: every node, the main job and the recorder end on it as on Ctrl-C, and a
    process still importing its modules (no handler yet) ends on it without a word, where
    SIGINT would print a KeyboardInterrupt's traceback into the job's output. All at once: a
    graph's nodes end in the time of the slowest, not of their sum.
    """
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGKILL):
        running = [p for p in procs if p.proc.poll() is None]
        if not running:
            break
        for p in running:
            try:
                os.killpg(p.proc.pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + timeout
        for p in running:
            try:
                p.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    for p in procs:
        p.close_log()
    return [p.proc.poll() for p in procs]


def wait_for(predicate, timeout: float, interval: float = 0.05, what: str = 'condition') -> None:
    """Poll predicate() until true; raise TimeoutError naming ``what``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(interval)
    raise TimeoutError(f'timed out after {timeout} s waiting for {what}')
