"""node_tools: the worker's superseded requests, a job started and an input refused as the
nodes report them on /diagnostics (a real rclpy node in a leased ROS_DOMAIN_ID)."""

import threading
from types import SimpleNamespace

import pytest

from roboturb_msgs_py.node_tools import DiagnosticsReporter, Worker
from roboturb_msgs_py.processes import DomainLease


def test_a_newer_request_supersedes_the_running_one_and_only_the_newest_is_reported(node):
    done, release = [], threading.Event()
    worker = Worker(lambda request, result, error: done.append((request, result, error)),
                    DiagnosticsReporter(node))
    try:
        first = worker.submit(lambda request: (release.wait(10), 'first')[1])
        second = worker.submit(lambda request: f'second {request}')
        assert (first, second) == (1, 2)
        assert not worker.is_current(first) and worker.is_current(second)
        release.set()
        assert worker.wait(second, 10) == ('second 2', None)
        assert worker.wait(first, 0.1) is None                 # superseded: no outcome
        answer = worker.answer(SimpleNamespace(), first, 0.1, str)
        assert (answer.success, answer.message) == (False, 'superseded by a newer request')
        assert [d[0] for d in done] == [2]                      # the first was discarded
    finally:
        release.set()
        worker.shutdown()


@pytest.fixture(scope='module')
def node():
    import rclpy
    from rclpy.context import Context
    with DomainLease() as lease:
        context = Context()
        rclpy.init(context=context, domain_id=lease.domain_id)
        n = rclpy.create_node('node_tools_test', context=context)
        yield n
        n.destroy_node()
        rclpy.shutdown(context=context)


def test_a_job_started_says_its_request_and_a_refused_input_keeps_the_busy_state(node):
    diag, release = DiagnosticsReporter(node), threading.Event()
    worker = Worker(lambda request, result, error: None, diag)
    try:
        assert diag.state == 'starting'
        diag.refused('grid rejected: no points', 'planning', served=False)
        assert (diag.state, diag.last_error) == ('waiting', 'grid rejected: no points')
        request = worker.start(lambda request: release.wait(10), 'planning a 3 x 4 grid',
                               'planning')
        assert diag.message == f'planning a 3 x 4 grid (request {request})'
        assert (diag.state, diag.progress) == ('planning', 0.0)
        worker.refused('grid rejected: folded', 'planning', served=False)
        assert diag.state == 'planning' and diag.last_error == 'grid rejected: folded'
        release.set()
        worker.wait(request, 10)
        diag.ok('planned', state='idle')
        worker.refused('grid rejected: NaN at point 3', 'planning', served=True)
        assert diag.state == 'idle'
    finally:
        release.set()
        worker.shutdown()


def test_a_job_reports_its_progress_only_while_its_request_is_current(node):
    diag = DiagnosticsReporter(node)
    release, halfway, ended, seen = threading.Event(), threading.Event(), threading.Event(), []

    def job(request):
        progress = worker.progress_of(request)
        seen.append((progress(40.0), diag.progress))
        halfway.set()
        release.wait(10)
        seen.append((progress(80.0), diag.progress))     # superseded meanwhile
        ended.set()

    worker = Worker(lambda request, result, error: None, diag)
    try:
        worker.start(job, 'solving', 'solving')
        assert halfway.wait(10)
        worker.submit(lambda request: None)
        release.set()
        assert ended.wait(10)
        assert seen == [(True, 40.0), (False, 40.0)]
    finally:
        release.set()
        worker.shutdown()


def test_a_callback_fails_as_an_error_while_the_node_runs_and_silently_once_it_ends():
    import rclpy
    from rclpy.context import Context

    from roboturb_msgs_py.node_tools import guarded

    def broken():
        raise RuntimeError('publisher gone')
    with DomainLease() as lease:
        context = Context()
        rclpy.init(context=context, domain_id=lease.domain_id)
        n = rclpy.create_node('node_tools_guarded', context=context)
        diag = DiagnosticsReporter(n)
        assert guarded(diag, 'tool pose')(broken)() is None
        assert diag.last_error == 'tool pose failed: RuntimeError: publisher gone'
        diag.ok('running')
        rclpy.shutdown(context=context)              # SIGTERM's shutdown of the context
        assert guarded(diag, 'tool pose')(broken)() is None
        assert diag.message == 'running'             # not an error: the node is ending
        n.destroy_node()
