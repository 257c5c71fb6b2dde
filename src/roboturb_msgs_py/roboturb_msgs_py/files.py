"""Atomic file and folder writes: readers see the old content or the whole new one, never a
part (a temporary file in the same folder, then a rename). No ROS imports.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator, Union

PathLike = Union[str, Path]


@contextlib.contextmanager
def atomic_path(path: PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    The parent folder is created; on an exception the temporary file is removed and ``path`` is
    left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: PathLike, text: str) -> None:
    """Write text to path atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def replace_dir_atomic(src: PathLike, dst: PathLike) -> None:
    """Put the finished folder ``src`` in place of ``dst`` (renames; the old one removed after)."""
    src, dst = Path(src), Path(dst)
    if dst.exists():
        old = dst.with_name(dst.name + '.old')
        shutil.rmtree(old, ignore_errors=True)
        os.replace(dst, old)
        os.replace(src, dst)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(src, dst)


def check_writable_dir(path: PathLike, what: str) -> str | None:
    """The reason ``path`` cannot be a folder to write into (created if missing), or None."""
    if not str(path):
        return None
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        return f'{what} {str(path)!r} cannot be created: {e.strerror}'
    if not p.is_dir():
        return f'{what} {str(path)!r} is not a folder'
    if not os.access(p, os.W_OK | os.X_OK):
        return f'{what} {str(path)!r} is not writable'
    return None

