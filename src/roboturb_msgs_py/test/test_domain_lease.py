"""DomainLease: an exclusive ROS_DOMAIN_ID per running graph, given back when its holder ends
(what lets main jobs run side by side and one after another)."""

import fcntl
import os
import subprocess
import sys

from roboturb_msgs_py.processes import DOMAIN_RANGE, LOCK_DIR, DomainLease

_HOLD = '''
import time
from roboturb_msgs_py.processes import DomainLease
with DomainLease() as lease:
    print(lease.domain_id, flush=True)
    time.sleep(60)
'''


def _free(domain: int) -> bool:
    """Whether no process holds the lease of ``domain`` (its lock taken and dropped at once)."""
    fd = os.open(LOCK_DIR / f'{domain}.lock', os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def test_leases_at_once_differ_and_each_is_given_back_on_exit():
    with DomainLease() as a, DomainLease() as b:
        assert a.domain_id != b.domain_id
        assert {a.domain_id, b.domain_id} <= set(DOMAIN_RANGE)
        assert not _free(a.domain_id) and not _free(b.domain_id)
    assert _free(a.domain_id) and _free(b.domain_id)


def test_another_process_s_lease_is_held_until_that_process_dies():
    p = subprocess.Popen([sys.executable, '-c', _HOLD], stdout=subprocess.PIPE, text=True)
    try:
        held = int(p.stdout.readline())
        assert not _free(held)
        with DomainLease() as mine:
            assert mine.domain_id != held
    finally:
        p.kill()                      # no exit code of its own: the kernel drops the lock
        p.wait(10)
    assert _free(held)
