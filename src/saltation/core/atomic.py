"""Atomic file replacement: write a temporary file beside the target, fsync it, rename it.

A reader therefore sees either the previous file or the complete new one, never a half-written
file under the final name; a failed write (full disk, lost permission) leaves the previous file
untouched and raises one :class:`~saltation.core.errors.SimulationError` naming the path.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from .errors import SimulationError


def _fsync(path: Path, directory: bool = False):
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def replacing(path):
    """``with replacing(p) as tmp: write(tmp)`` -- then ``tmp`` is fsync'ed and renamed to ``p``."""
    path = Path(path)
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise SimulationError(f"cannot write {path} ({exc.strerror or exc}); the previous file, if any, is "
                              "unchanged") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    _fsync(path.parent, directory=True)


def write_atomic(path, writer):
    """Call ``writer(binary file object)`` and put the result at ``path`` atomically."""
    with replacing(path) as tmp, open(tmp, "wb") as fh:
        writer(fh)
