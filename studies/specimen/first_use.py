"""Specimens made by a campaign's own procedure on first use and kept as files: the check that a
cached file is usable (it loads, its exact-state sidecar matches, it was made by this procedure
version and engine build, and the caller's own test passes), and the make-once step under a file
lock, so that yade-batch rows needing the same specimen build it once and share it."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional

from studies.core.filelock import FileLock, lock_path
from studies.specimen import format as specimen_format
from studies.specimen.files import EngineStateError, exact_state
from studies.specimen.procedure import engine_fingerprint


def usable(path, version_key: str, version: int, check: Optional[Callable] = None):
    """(Specimen, state, None) of a usable cached file, or (None, None, why not)."""
    p = Path(path)
    if not p.is_file():
        return None, None, "not made yet"
    try:
        spec = specimen_format.load_specimen(str(p))
        state = exact_state(p, spec)
    except (specimen_format.SpecimenFileError, EngineStateError) as exc:
        return None, None, f"unusable ({exc})"
    prm = (spec.provenance or {}).get("parameters") or {}
    if prm.get(version_key) != version or prm.get("engine_build") != engine_fingerprint():
        return None, None, "made by another procedure version or engine build"
    why = check(spec) if check else None
    return (None, None, why) if why else (spec, state, None)


def made_once(path, is_usable: Callable, make: Callable, lock_prefix: str):
    """(path, Specimen, state): the cached file if usable, else make(path, why) under the lock
    (it writes the file), checked again after."""
    p = Path(path)
    spec, state, why = is_usable(p)
    if spec is not None:
        return p, spec, state
    p.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(lock_path(p, lock_prefix)):
        spec, state, why = is_usable(p)
        if spec is None:
            make(p, why)
            spec, state, why = is_usable(p)
            if spec is None:
                raise RuntimeError(f"{p}: the specimen just made is not usable: {why}")
    return p, spec, state
