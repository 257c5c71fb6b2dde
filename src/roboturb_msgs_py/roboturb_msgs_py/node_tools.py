"""Helpers every Roboturb node uses: declared, validated parameters, a /diagnostics reporter,
and the demo_nodes_py main.

Parameters come from one settings dataclass (:mod:`roboturb_msgs_py.params`): each is declared
with a ParameterDescriptor (description, range), validated in ``add_on_set_parameters_callback``
(a bad value is rejected with its reason and the node keeps its previous value), and mirrored
into :attr:`NodeParameters.values` once accepted.
"""

from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading
import time
import traceback
from typing import Any, Callable, Optional

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node

from .diagnostics import ERROR, OK, WARN, diagnostic_array, diagnostic_status
from .names import TOPIC_DIAGNOSTICS
from .params import ParamSpec, settings_from, specs_of
from .pools import shutdown_all
from .qos import diagnostics_qos


class StartupRefused(ValueError):
    """A node cannot start as configured (a bad parameter, a posture it must not start in):
    :func:`run_node` prints the reason as one line and exits with status 2.
    """


EXIT_REFUSED = 2


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ROS ParameterDescriptor of one parameter (description, range, read-only)."""
    d = ParameterDescriptor(name=spec.name, description=spec.description,
                            read_only=spec.read_only)
    default = spec.default
    if spec.low is None or spec.high is None or isinstance(default, (list, tuple, bool)):
        return d
    if isinstance(default, int):
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                        step=0)]
    elif isinstance(default, float):
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
    return d


class NodeParameters:
    """A node's parameters declared from a settings dataclass and kept in step with it.

    ``check_all(settings)`` (optional) validates the combination (e.g. delta < dc) and returns a
    reason or None; ``on_change(names)`` is called after accepted changes.
    """

    def __init__(self, node: Node, cls: type,
                 check_all: Optional[Callable[[Any], Optional[str]]] = None,
                 on_change: Optional[Callable[[list[str]], None]] = None) -> None:
        self.cls = cls
        self.specs = {s.name: s for s in specs_of(cls)}
        self.check_all = check_all
        self.on_change = on_change
        self.values: dict[str, Any] = {}
        for s in self.specs.values():
            p = node.declare_parameter(s.name, s.ros_default(), descriptor(s))
            reason = s.validate(p.value)
            if reason:
                raise StartupRefused(f'parameter {reason}')
            self.values[s.name] = p.value
        reason = self._combined(self.values)
        if reason:
            raise StartupRefused(f'parameters: {reason}')
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def _combined(self, values: dict[str, Any]) -> Optional[str]:
        if self.check_all is None:
            return None
        try:
            return self.check_all(settings_from(self.cls, values))
        except (TypeError, ValueError) as e:
            return str(e)

    def _on_set(self, params) -> SetParametersResult:
        candidate = dict(self.values)
        for p in params:
            spec = self.specs.get(p.name)
            if spec is None:
                continue
            reason = spec.validate(p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            candidate[p.name] = p.value
        reason = self._combined(candidate)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _post_set(self, params) -> None:
        changed = [p.name for p in params if p.name in self.specs]
        for p in params:
            if p.name in self.specs:
                self.values[p.name] = p.value
        if changed and self.on_change is not None:
            self.on_change(changed)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def settings(self) -> Any:
        """The current values as an instance of the settings dataclass."""
        return settings_from(self.cls, self.values)


class DiagnosticsReporter:
    """Publishes this node's status on /diagnostics: a level, a message and key figures.

    The key ``state`` names the node's state, ``progress`` (percent) the progress of long
    work, and ``last_error`` the last error in plain words until the next one.
    """

    def __init__(self, node: Node, name: Optional[str] = None) -> None:
        self.node = node
        self.name = name or node.get_fully_qualified_name()
        self.pub = node.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, diagnostics_qos())
        self.level, self.message, self.values = OK, 'starting', {}
        self.state = 'starting'
        self.last_error = 'none'
        self.progress = 0.0
        self.standing: dict = {}        # values published with every report (set by keep)

    def keep(self, key: str, value: Any) -> None:
        """A value published with every report until changed (e.g. the scene in use)."""
        self.standing[key] = value

    def report(self, level: bytes, message: str, values: Optional[dict] = None,
               state: Optional[str] = None) -> None:
        self.level, self.message = level, message
        if state is not None:
            self.state = state
        if values is not None:
            self.values = dict(values)
        self.publish()

    def ok(self, message: str, values: Optional[dict] = None,
           state: Optional[str] = None) -> None:
        self.report(OK, message, values, state)

    def warn(self, message: str, values: Optional[dict] = None,
             state: Optional[str] = None) -> None:
        self.node.get_logger().warning(message)
        self.report(WARN, message, values, state)

    def error(self, message: str, values: Optional[dict] = None,
              state: Optional[str] = None) -> None:
        """Report an error; it stays in ``last_error`` until the next one."""
        self.node.get_logger().error(message)
        self.last_error = message
        self.report(ERROR, message, values, state)

    def refused(self, message: str, busy: str, served: bool) -> None:
        """An input refused (ERROR): the state stays ``busy`` while the node's job runs, else
        it is 'idle' once the node has published an output, 'waiting' before.
        """
        self.error(message, state=self.state if self.state == busy else
                   'idle' if served else 'waiting')

    def set_progress(self, percent: float) -> None:
        self.progress = float(percent)
        self.publish()

    def publish(self) -> None:
        values = {'state': self.state, 'progress': self.progress, **self.values,
                  **self.standing, 'last_error': self.last_error}
        status = diagnostic_status(self.name, self.level, self.message, values)
        try:
            self.pub.publish(diagnostic_array(self.node.get_clock().now().to_msg(), [status]))
        except Exception:  # noqa: BLE001 - the context may be shutting down
            pass


def guarded(diag: DiagnosticsReporter, what: str):
    """Decorator for callbacks: an exception is reported (ERROR, with its reason) and not
    raised, so the node stays up; once the node's context is shut down (SIGTERM, Ctrl-C), a
    callback still running fails on it and that is not reported.
    """
    def wrap(fn):
        def inner(*args, **kwargs):
            try:
                return fn(*args, **kwargs)
            except Exception as e:  # noqa: BLE001 - no exception escapes a callback
                if not diag.node.context.ok():
                    return None        # the node is ending (its context shut down): no error
                diag.node.get_logger().debug(traceback.format_exc())
                diag.error(f'{what} failed: {type(e).__name__}: {e}')
                return None
        return inner
    return wrap


class Worker:
    """Long work off the executor's thread: one job at a time, a new request supersedes the
    waiting one, and a finished job whose request was superseded is discarded.

    ``submit(fn)`` returns a request number; ``fn(request)`` runs on the worker thread and its
    result (or exception) goes to ``on_done(request, result, error)``, still on the worker
    thread, only while no newer request exists. ``wait(request, timeout)`` blocks a caller
    (a service in a reentrant callback group) until that request is done or superseded. A job
    learns that it was superseded (or that the node is ending) from ``is_current(request)``:
    make it the ``cancelled`` of the job's :class:`~roboturb_msgs_py.budget.Budget`.

    The worker says its jobs on the node's ``diag``. Its ``lock`` is the node's status lock:
    the report of a started job, of a refused input and the publication of a finished one (the
    node's ``on_done`` takes the lock) exclude each other, so the diagnostics always name the
    job that runs.
    """

    def __init__(self, on_done: Callable[[int, Any, Optional[BaseException]], None],
                 diag: 'DiagnosticsReporter') -> None:
        self._on_done = on_done
        self.diag = diag
        self.lock = threading.Lock()
        self._cv = threading.Condition()
        self._pending: Optional[tuple[int, Callable[[int], Any]]] = None
        self._latest = 0
        self._finished: dict[int, tuple[Any, Optional[BaseException]]] = {}
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        _WORKERS.append(self)

    @property
    def latest(self) -> int:
        return self._latest

    def is_current(self, request: int) -> bool:
        """True while no newer request has been submitted and the worker is not stopped."""
        return request == self._latest and not self._stop

    def submit(self, fn: Callable[[int], Any]) -> int:
        with self._cv:
            self._latest += 1
            self._pending = (self._latest, fn)
            self._cv.notify_all()
            return self._latest

    def start(self, fn: Callable[[int], Any], what: str, state: str) -> int:
        """Submit ``fn`` and say it: level OK, progress 0, the message ``what`` and the request
        number, the node's state ``state``.
        """
        with self.lock:
            request = self.submit(fn)
            self.diag.progress = 0.0
            self.diag.ok(f'{what} (request {request})', state=state)
        return request

    def refused(self, message: str, busy: str, served: bool) -> None:
        """Say an input refused (:meth:`DiagnosticsReporter.refused`) under the status lock."""
        with self.lock:
            self.diag.refused(message, busy, served)

    def progress_of(self, request: int) -> Callable[[float], bool]:
        """A job's progress callback: ``progress(percent)`` says it while ``request`` is
        current, and returns whether it is (a superseded job stops there, or runs on unheard).
        """
        def progress(percent: float) -> bool:
            with self.lock:
                if not self.is_current(request):
                    return False
                self.diag.set_progress(percent)
                return True
        return progress

    def wait(self, request: int, timeout: float) -> Optional[tuple[Any, Optional[BaseException]]]:
        """(result, error) of the request, or None if it was superseded or timed out."""
        with self._cv:
            self._cv.wait_for(lambda: request in self._finished or request < self._latest
                              or self._stop, timeout)
            return self._finished.pop(request, None)

    def answer(self, response, request: int, timeout: float,
               describe: Callable[[Any], str]):
        """Fill a std_srvs/Trigger response with the outcome of a request (waits for it)."""
        done = self.wait(request, timeout)
        if done is None:
            response.success, response.message = False, 'superseded by a newer request'
        elif done[1] is not None:
            response.success, response.message = False, str(done[1])
        else:
            response.success, response.message = True, describe(done[0])
        return response

    def shutdown(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()

    def _run(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._pending is not None or self._stop)
                if self._stop:
                    return
                request, fn = self._pending
                self._pending = None
            result, error = None, None
            try:
                result = fn(request)
            except Exception as e:  # noqa: BLE001 - reported through on_done
                error = e
            if self.is_current(request):
                try:
                    self._on_done(request, result, error)
                except Exception:  # noqa: BLE001 - the reporter must not kill the worker
                    # a signal closes the context at once: a job that ends then cannot
                    # publish its result, and that is the shutdown, not a fault to print
                    if not self._stop and _context_ok():
                        traceback.print_exc()
            with self._cv:
                self._finished = {k: v for k, v in self._finished.items() if k >= request - 4}
                self._finished[request] = (result, error)
                self._cv.notify_all()


_WORKERS: list[Worker] = []


def _context_ok() -> bool:
    """Whether rclpy's default context is still up (not shut down by a signal)."""
    import rclpy
    return rclpy.ok()


def stop_workers() -> None:
    """Stop every Worker of this process (their jobs see is_current false; waits return)."""
    for w in list(_WORKERS):
        w.shutdown()


class Periodic:
    """Call ``fn()`` every 1 / ``rate_hz()`` s of wall clock on a thread of its own, until
    :meth:`stop` or ``ok()`` turns false; a late call is not caught up (the next period starts
    from it). For a node's steady loops (the driver's control tick, the IK's tool pose): an
    executor's timer woke Python for each period at ~1 ms of CPU here, this thread at ~0.05 ms.
    ``fn`` must not raise (wrap it with :func:`guarded`).
    """

    def __init__(self, name: str, rate_hz: Callable[[], float], fn: Callable[[], None],
                 ok: Callable[[], bool]) -> None:
        self._rate, self._fn, self._ok = rate_hz, fn, ok
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        due = time.monotonic()
        while not self._stop.is_set() and self._ok():
            due += 1.0 / self._rate()
            late = time.monotonic() - due
            if late < 0.0:
                self._stop.wait(-late)
            else:
                due = time.monotonic()
            if self._stop.is_set():
                return
            self._fn()

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)


def _join_and_exit(timeout: float) -> None:
    """Wait up to ``timeout`` s for the threads that would keep the process alive (a worker
    finishing a compiled chunk: its work was asked to stop), name any still there on stderr,
    and end the process with code 0. The node is shut down and its files were written
    atomically; the interpreter's own finalization of a large heap (numba, rclpy, Fast DDS)
    took 0.7-0.9 s after the node had ended.
    """
    deadline = time.monotonic() + timeout
    me = threading.current_thread()
    for t in threading.enumerate():
        if t is not me and not t.daemon:
            t.join(max(0.0, deadline - time.monotonic()))
    stuck = [t.name for t in threading.enumerate() if t is not me and not t.daemon
             and t.is_alive()]
    if stuck:
        print(f'[run_node] threads {stuck} still busy {timeout:.1f} s after shutdown; '
              'exiting', file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def end_with_the_launcher() -> None:
    """A node (or a job) started by the project's launcher (or a test's graph) ends with it:
    SIGTERM, the node's clean shutdown, when that process dies, killed or not. Left in a
    domain whose lease died with the launcher, a node would meet the next graph leased there.
    A node started otherwise (ros2 run, ros2 launch) is untouched.
    """
    from .processes import PARENT_PID_ENV, end_with_parent, process_alive
    parent = os.environ.get(PARENT_PID_ENV, '')
    if not parent.isdigit():
        return
    if os.getppid() != int(parent):
        if not process_alive(int(parent)):             # the launcher is already gone
            os.kill(os.getpid(), signal.SIGTERM)
        return                                         # started by another process of it
    end_with_parent(int(parent))


def _signal_shutdown_over(rclpy, timeout: float = 0.5) -> None:
    """Wait (at most ``timeout`` s) until a signal's shutdown of the context is over.

    rclpy's signal thread wakes the executor, then shuts the context down; this thread may
    meanwhile be destroying the nodes, and the last node's destruction deletes Fast DDS's
    participant: once in about 50 interrupted solves that crashed the IK node (SIGSEGV in a
    thread without Python, the main thread in the node's destruction).
    """
    deadline = time.monotonic() + timeout
    while rclpy.ok() and time.monotonic() < deadline:
        time.sleep(0.002)


def _shutdown(rclpy) -> None:
    """rclpy.try_shutdown(), where a signal's own shutdown may have closed the context
    between try_shutdown's check and its call (seen once: "rcl_shutdown already called").
    """
    from rclpy._rclpy_pybind11 import RCLError
    try:
        rclpy.try_shutdown()
    except RCLError as e:
        if 'already called' not in str(e):
            raise


def _quiet_unraisable(unraisable) -> None:
    """sys.unraisablehook: an rclpy Executor whose __init__ a signal interrupted fails in its
    __del__ (AttributeError '_sigint_gc'); that one is the signal's doing, not a fault to
    print. Anything else goes to the default hook.
    """
    obj = getattr(unraisable.object, '__qualname__', '')
    if isinstance(unraisable.exc_value, AttributeError) and obj == 'Executor.__del__':
        return
    sys.__unraisablehook__(unraisable)


def run_node(node_class, args=None, threads: int = 1) -> None:
    """The demo_nodes_py main: init, spin until Ctrl-C, SIGTERM or external shutdown, clean up.

    rclpy's default signal handlers turn SIGINT and SIGTERM into a shutdown of the context, so
    both end here with exit code 0, within a second whatever the node is doing: the running
    work is asked to stop (budgets see :func:`pools.stopping`), worker threads get half a
    second to finish a compiled chunk, and the process then ends. ``threads`` > 1 spins a
    multi-threaded executor, shut down explicitly at the end.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
    # `kill -USR1 <pid>` prints every thread's stack to stderr (diagnosing a hang)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    # a fault in compiled code (numba, rcl, Fast DDS) prints every thread's Python stack
    faulthandler.enable(all_threads=True)
    sys.unraisablehook = _quiet_unraisable
    rclpy.init(args=args)
    end_with_the_launcher()
    node = None
    executor = None
    clean = False
    refused: Optional[str] = None
    try:
        try:
            node = node_class()
        except StartupRefused as e:
            refused = str(e)
            return
        # the start-up's objects (rclpy, numpy, numba's compiler: ~130 000) leave the
        # collector's care: a full collection walked them in ~100 ms, a joint_states gap
        gc.collect()
        gc.freeze()
        if threads > 1:
            # services that wait for worker results run beside the parameter services; a
            # short switch interval keeps them answering while a worker thread computes
            sys.setswitchinterval(0.001)
            executor = MultiThreadedExecutor(num_threads=threads)
            rclpy.spin(node, executor)
        else:
            rclpy.spin(node)
        clean = True
    except (KeyboardInterrupt, ExternalShutdownException):
        clean = True
        _signal_shutdown_over(rclpy)
    except Exception:
        # a signal may close the context while an executor thread waits: that is a shutdown
        if rclpy.ok():
            raise
        clean = True
    finally:
        stop_workers()
        if executor is not None:
            executor.shutdown(timeout_sec=0.3)
            # rclpy leaves its thread pool to the interpreter's exit; end it here (private
            # attribute of MultiThreadedExecutor, checked)
            pool = getattr(executor, '_executor', None)
            if pool is not None and hasattr(pool, 'shutdown'):
                pool.shutdown(wait=False, cancel_futures=True)
        if node is not None:
            node.destroy_node()
        # the algorithm modules' worker threads would keep the process alive
        shutdown_all(wait=False)
        _shutdown(rclpy)
        if refused is not None:
            name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else 'node'
            print(f'{name}: refused to start: {refused}', file=sys.stderr, flush=True)
            sys.stdout.flush()
            os._exit(EXIT_REFUSED)
    if clean:
        _join_and_exit(0.5)
