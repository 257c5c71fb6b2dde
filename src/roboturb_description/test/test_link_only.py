"""link_only: the code of a kernel only compiled code calls is linked into its caller, not
emitted on its own, and what the caller computes does not change.

Each case runs a small kernel family (two inner kernels under a root, written into a temporary
folder with its own numba cache) in a fresh process, as the warm-up and the nodes do: with
link-only on and off, from an empty cache, from the inner kernels' cached bitcode only, and
from a full cache.
"""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

FAMILY = '''
import numpy as np
from roboturb_description.jit import inner, kernel


@inner
def _rotate(c, s, x, y):
    return c * x - s * y, s * x + c * y


@inner
def _turns(angles, p, out):
    x, y = p[0], p[1]
    for k in range(angles.shape[0]):
        x, y = _rotate(np.cos(angles[k]), np.sin(angles[k]), x, y)
    out[0] = x
    out[1] = y
    return x * x + y * y


@kernel
def turned(angles, p, out):
    return _turns(angles, p, out)
'''

RUN = '''
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from roboturb_description import link_only
import family
rng = np.random.default_rng(7)
angles, p, out = rng.uniform(-3.0, 3.0, 200), np.array([0.3, -1.1]), np.empty(2)
r2 = family.turned(angles, p, out)
inner = [family._rotate, family._turns]
print(json.dumps({
    'active': link_only.install(),
    'values': [float(v).hex() for v in (*out, r2)],
    'angle': float(angles.sum()),
    'linked_only': [bool(getattr(o.library, '_roboturb_link_only', False))
                    for f in inner for o in f.overloads.values()],
    'inner_hits': [sum(f.stats.cache_hits.values()) for f in inner],
    'inner_compiled': [sum(f.stats.cache_misses.values()) for f in inner],
    'root_hits': sum(family.turned.stats.cache_hits.values()),
}))
'''


def _run(folder, **env) -> dict:
    run = dict(os.environ, NUMBA_CACHE_DIR=str(folder / 'cache'), ROBOTURB_LINK_ONLY='1')
    run.update(env)
    run.pop('NUMBA_DISABLE_JIT', None)
    done = subprocess.run([sys.executable, '-c', RUN, str(folder)], env=run,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.fixture
def family(tmp_path):
    def make(name):
        folder = tmp_path / name
        folder.mkdir()
        (folder / 'family.py').write_text(textwrap.dedent(FAMILY))
        return folder
    return make


def test_inner_kernels_are_linked_only_and_the_root_computes_the_same(family):
    """From an empty cache: with link-only the inner kernels' libraries are linked only, and
    the root's result is, to the bit, the one numba computes without it; both are the point
    turned by the sum of the angles (to 1e-12) with its norm kept (a rotation).
    """
    on = _run(family('on'))
    off = _run(family('off'), ROBOTURB_LINK_ONLY='0')
    assert on['active'] and not off['active']
    assert on['linked_only'] == [True, True] and on['inner_compiled'] == [1, 1]
    assert off['linked_only'] == [False, False]
    assert on['values'] == off['values']
    x, y, r2 = (float.fromhex(v) for v in on['values'])
    a, p = on['angle'], np.array([0.3, -1.1])
    expected = [np.cos(a) * p[0] - np.sin(a) * p[1], np.sin(a) * p[0] + np.cos(a) * p[1]]
    np.testing.assert_allclose([x, y], expected, atol=1e-12)
    assert r2 == pytest.approx(p @ p, abs=1e-12)


def test_a_root_compiled_over_cached_inner_kernels_and_a_cached_root_compute_the_same(family):
    """The inner kernels' cache entries (their linked LLVM bitcode) serve a root compiled in a
    later process, and a root loaded from the cache computes the same again: what the warm-up
    leaves for the nodes.
    """
    folder = family('cached')
    first = _run(folder)
    cache = folder / 'cache'
    roots = [f for f in cache.rglob('*') if f.is_file() and 'turned' in f.name]
    assert roots, sorted(str(f) for f in cache.rglob('*'))
    for f in roots:
        f.unlink()
    over_inner = _run(folder)
    # _turns from its cache (with _rotate linked in it), nothing inner compiled again
    assert over_inner['inner_hits'] == [0, 1] and over_inner['inner_compiled'] == [0, 0]
    assert over_inner['root_hits'] == 0
    assert over_inner['values'] == first['values']
    loaded = _run(folder)
    assert loaded['root_hits'] == 1 and loaded['inner_hits'] == [0, 0]
    assert loaded['values'] == first['values']
