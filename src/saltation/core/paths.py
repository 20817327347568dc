"""Where the package keeps what it makes: ``$SALTATION_CACHE`` (default ``~/.cache/saltation``)."""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """The root of the compiled steps (``numba/``) and the settled beds (``beds/``)."""
    root = os.environ.get("SALTATION_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "saltation"
