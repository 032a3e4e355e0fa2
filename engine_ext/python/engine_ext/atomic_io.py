"""Atomic file writes for long runs: a temp file in the same folder, fsync, os.replace.
An interrupted write leaves the previous file intact and no temp file behind."""
import os
import tempfile
from pathlib import Path

import numpy as np


def _file_mode():
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path, write, binary=True):
    """Calls write(fh) on a temp file next to `path`, then replaces `path` with it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=str(path.parent))
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8"})) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_savez(path, arrays, compressed=False):
    save = np.savez_compressed if compressed else np.savez
    atomic_write(path, lambda fh: save(fh, **arrays))


def atomic_write_text(path, text):
    atomic_write(path, lambda fh: fh.write(text), binary=False)
