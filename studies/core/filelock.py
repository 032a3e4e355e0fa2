"""An exclusive advisory lock (fcntl.flock) on a lock file in the temp folder, for the specimens
that yade-batch rows make on first use: the first row builds, the others wait and then reuse."""
from __future__ import annotations

import fcntl
import hashlib
import tempfile
from pathlib import Path


class FileLock:
    """Exclusive advisory lock on a lock file, released on exit."""

    def __init__(self, path):
        self.path = str(path)

    def __enter__(self):
        self.fh = open(self.path, "a")
        fcntl.flock(self.fh.fileno(), fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        fcntl.flock(self.fh.fileno(), fcntl.LOCK_UN)
        self.fh.close()
        return False


def lock_path(target, prefix="specimen") -> Path:
    """The lock file of a target file (one per resolved path)."""
    h = hashlib.sha256(str(Path(target).resolve()).encode()).hexdigest()[:16]
    return Path(tempfile.gettempdir()) / f"{prefix}_{h}.lock"
