"""Which packages' numba caches a build leaves stale, for scripts/setup.sh.

numba checks only the content of a kernel's own file, so a kernel that inlines a function (or
freezes a constant) of another module would load stale machine code after that module changed.
A package's caches are therefore kept only while its key is unchanged: a hash of its own
modules and of the keys of the roboturb packages it runs on (package.xml's depend and
exec_depend, recursively). A change to a test, a config file or the README leaves every key as
it was; a change to roboturb_ik recompiles the IK alone.

    python scripts/kernel_caches.py stale    # delete the caches of packages whose key changed
    python scripts/kernel_caches.py record   # after a successful warm-up: keep the keys
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
KEYS = ROOT / 'build' / '.roboturb-kernel-keys.json'
_RUN_DEPEND = re.compile(r'<(?:exec_)?depend>\s*(roboturb_\w+)\s*</(?:exec_)?depend>')


def packages(root: Path = ROOT) -> dict[str, list[str]]:
    """Each package under root/src with the roboturb packages it runs on."""
    found = {}
    for xml in sorted(root.glob('src/*/package.xml')):
        found[xml.parent.name] = sorted(set(_RUN_DEPEND.findall(xml.read_text())))
    return found


def _own_hash(root: Path, package: str) -> str:
    h = hashlib.sha256()
    for path in sorted((root / 'src' / package / package).rglob('*.py')):
        h.update(str(path.relative_to(root)).encode() + b'\0' + path.read_bytes() + b'\0')
    return h.hexdigest()


def keys(root: Path = ROOT) -> dict[str, str]:
    """Each package's key: its modules' hash and its dependencies' keys."""
    deps, done = packages(root), {}

    def key(package: str, seen: tuple = ()) -> str:
        if package not in done:
            if package in seen:
                raise SystemExit(f'kernel_caches: a dependency cycle through {package}')
            h = hashlib.sha256(_own_hash(root, package).encode())
            for dep in deps.get(package, []):
                if dep in deps:
                    h.update(key(dep, seen + (package,)).encode())
            done[package] = h.hexdigest()[:16]
        return done[package]

    return {package: key(package) for package in deps}


def _caches(package: str) -> list[Path]:
    return [p for p in (ROOT / 'install' / package).rglob('*')
            if p.suffix in ('.nbi', '.nbc') and p.parent.name == '__pycache__']


def stale() -> None:
    try:
        kept = json.loads(KEYS.read_text())
    except (OSError, ValueError):
        kept = {}
    now = keys()
    changed = [p for p in now if kept.get(p) != now[p]]
    for package in changed:
        for path in _caches(package):
            path.unlink()
    print('[setup] numba caches: ' + (f"recompiling {', '.join(changed)}" if changed
                                      else 'all kept (no module of a kernel package changed)'))


def record() -> None:
    KEYS.parent.mkdir(parents=True, exist_ok=True)
    tmp = KEYS.with_suffix('.tmp')
    tmp.write_text(json.dumps(keys(), indent=1, sort_keys=True))
    os.replace(tmp, KEYS)


if __name__ == '__main__':
    commands = {'stale': stale, 'record': record}
    if len(sys.argv) != 2 or sys.argv[1] not in commands:
        raise SystemExit(f'usage: python {sys.argv[0]} stale|record')
    commands[sys.argv[1]]()
