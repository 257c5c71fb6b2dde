"""The acquire loads and release stores the IK's two threads hand points over with."""

import threading

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from roboturb_ik.atomics import load_acquire, store_release


@njit(nogil=True)
def _produce(data, sync, n):
    for i in range(n):
        data[i] = 3 * i + 1
        store_release(sync, 0, i + 1)


@njit(nogil=True)
def _consume(data, sync, n):
    """Reads every value as soon as the producer's counter covers it; counts wrong ones."""
    i = wrong = 0
    while i < n:
        ready = load_acquire(sync, 0)             # reloaded each pass: not hoisted
        while i < ready:
            wrong += data[i] != 3 * i + 1
            i += 1
    return wrong


def test_a_counter_stored_with_release_hands_over_every_write_before_it():
    n = 200_000
    data, sync = np.zeros(n, dtype=np.int64), np.zeros(8, dtype=np.int64)
    out = []
    consumer = threading.Thread(target=lambda: out.append(_consume(data, sync, n)))
    consumer.start()
    _produce(data, sync, n)
    consumer.join(timeout=60)
    assert not consumer.is_alive() and out == [0]
    assert sync[0] == n


def test_only_int64_vectors_are_accepted():
    @njit
    def load(a):
        return load_acquire(a, 0)
    with pytest.raises((TypeError, TypingError), match="int64 vector"):
        load(np.zeros(2, dtype=np.int32))
