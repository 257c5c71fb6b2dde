"""The algorithm modules' worker pools: created on first use, ended together, started again."""

import threading

from roboturb_msgs_py.pools import LazyPool, shutdown_all


def _threads(name):
    return [t for t in threading.enumerate() if t.name.startswith(name) and t.is_alive()]


def test_shutdown_all_ends_every_pool_and_the_next_use_starts_it_again():
    a, b = LazyPool(2, 'test-pool-a'), LazyPool(1, 'test-pool-b')
    assert not _threads('test-pool-')                       # nothing until first use
    assert list(a.get().map(lambda x: x * x, range(4))) == [0, 1, 4, 9]
    assert b.get().submit(sum, [1, 2]).result() == 3
    assert _threads('test-pool-a') and _threads('test-pool-b')
    shutdown_all()
    assert not _threads('test-pool-')                       # joined, not left idle
    assert a.get().submit(len, 'abc').result() == 3
    shutdown_all()
    assert not _threads('test-pool-')
