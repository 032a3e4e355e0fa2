"""The one reader and writer of engine_ext's exact state files.

`Simulation.get_state()` (C++) returns the whole dynamic state as a dict of numbers, lists
and numpy arrays; `Simulation.set_state()` (C++) restores it, so that a resumed or branched
run repeats the uninterrupted one bit for bit. This module stores such a dict in a file and
reads it back, and nothing else in the project writes engine state:

    digest = state_io.save(path, sim.get_state(), meta={...}, extra={"rows": rows})
    state, meta, extra = state_io.load(path, expect_sha256=digest)
    sim.set_state(state)

File: an .npz (written atomically: temp file, fsync, rename) with one array per state entry,
the caller's extra arrays under ``extra__<name>``, and a JSON header ``__meta__`` holding the
format name, the state version, the Python kind of each entry (so ints, floats and lists
come back as they went in), the SHA-256 of the state arrays (``sha256``, the state's
identity, recorded by specimen files) and the SHA-256 of everything else (``file_sha256``).
A truncated or altered file is refused whole (StateFileError) before anything is returned.
Files written before this module (the specimen sidecars of studies.specimen, format
"engine_ext-state" without ``file_sha256``) read unchanged; older state versions are
migrated by set_state in C++.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Dict, Optional, Tuple

import numpy as np

from .atomic_io import atomic_savez

FORMAT = "engine_ext-state"
META_KEY = "__meta__"
EXTRA_PREFIX = "extra__"


class StateFileError(ValueError):
    """An engine-state file is missing, unreadable, corrupted or not the one expected."""


_PARTICLE_KEYS = ("positions_m", "velocities_m_per_s", "spins_rad_per_s", "forces_N", "torques_Nm", "x_at_build_m")
_PAIR_KEYS = ("pair_ij", "pair_image", "pair_flags", "pair_scalars", "pair_tangential_force_N",
              "pair_rolling_moment_Nm", "pair_force_on_i_N", "pair_torque_on_i_Nm", "pair_torque_on_j_Nm")


def in_particle_order(state: dict) -> dict:
    """The same physical state with its particles in the user's order (particle id = slot).

    A Simulation run with options(reorder=True) keeps its particles in spatial order and its
    get_state() names the particle of each slot in ``particle_id``; this maps every
    per-particle array and every particle index back to the user's order (pairs sorted by
    (i, j), wall contacts stay in (wall, particle) order). set_state accepts either form, and
    the motion from both is bitwise the same. A state without ``particle_id`` is returned as is."""
    if "particle_id" not in state:
        return state
    pid = np.asarray(state["particle_id"], dtype=np.int64)
    out = {k: v for k, v in state.items() if k != "particle_id"}
    for k in _PARTICLE_KEYS:
        a = np.asarray(state[k])
        b = np.empty_like(a)
        b[pid] = a
        out[k] = b
    ij = pid[np.asarray(state["pair_ij"], dtype=np.int64).reshape(-1, 2)]
    order = np.lexsort((ij[:, 1], ij[:, 0]))
    for k in _PAIR_KEYS:
        out[k] = (ij if k == "pair_ij" else np.asarray(state[k]))[order]
    if "wall_contact_ids" in state:
        w = np.array(state["wall_contact_ids"], dtype=np.int64).reshape(-1, 2)
        w[:, 1] = pid[w[:, 1]]
        out["wall_contact_ids"] = w
    return out


def to_arrays(state: dict) -> Tuple[Dict[str, np.ndarray], Dict[str, str]]:
    """(arrays, kinds): each entry as a numpy array, and the Python kind to restore it as."""
    arrays, kinds = {}, {}
    for k, v in state.items():
        if isinstance(v, (bool, np.bool_)):
            arrays[k], kinds[k] = np.array(bool(v)), "bool"
        elif isinstance(v, (int, np.integer)):
            arrays[k], kinds[k] = np.array(int(v), dtype=np.int64), "int"
        elif isinstance(v, (float, np.floating)):
            arrays[k], kinds[k] = np.array(float(v), dtype=np.float64), "float"
        elif isinstance(v, (list, tuple)):
            arrays[k], kinds[k] = np.array(v, dtype=np.float64), "list"
        else:
            arrays[k], kinds[k] = np.ascontiguousarray(np.asarray(v)), "array"
    return arrays, kinds


_RESTORE = {"bool": lambda a: bool(a), "int": lambda a: int(a), "float": lambda a: float(a),
            "list": lambda a: [float(v) for v in a.tolist()], "array": lambda a: np.array(a)}


def from_arrays(arrays: Dict[str, np.ndarray], kinds: Dict[str, str]) -> dict:
    """Inverse of to_arrays."""
    out = {}
    for k, kind in kinds.items():
        if kind not in _RESTORE:
            raise StateFileError(f"state entry {k!r}: unknown kind {kind!r}")
        out[k] = _RESTORE[kind](arrays[k])
    return out


def digest(arrays: Dict[str, np.ndarray]) -> str:
    """SHA-256 over names, dtypes, shapes and bytes, in name order."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode() + b"\0" + a.dtype.str.encode() + b"\0" + repr(tuple(a.shape)).encode() + b"\0")
        h.update(a.tobytes())
    return h.hexdigest()


def _file_digest(extra_arrays: Dict[str, np.ndarray], meta: dict) -> str:
    body = {k: v for k, v in meta.items() if k != "file_sha256"}
    return hashlib.sha256((digest(extra_arrays) + json.dumps(body, sort_keys=True)).encode()).hexdigest()


def state_digest(state: dict) -> str:
    """The identity of a state dict: the `sha256` that save() records for it."""
    return digest(to_arrays(state)[0])


def save(path, state: dict, meta: Optional[dict] = None, extra: Optional[Dict[str, np.ndarray]] = None,
         compressed: bool = True) -> str:
    """Writes a state dict (and optional extra arrays and JSON-able meta) atomically; returns
    the state's SHA-256."""
    arrays, kinds = to_arrays(state)
    extra_arrays = {EXTRA_PREFIX + k: np.ascontiguousarray(np.asarray(v)) for k, v in (extra or {}).items()}
    for k in extra_arrays:
        if k in arrays:
            raise ValueError(f"extra array {k!r} collides with a state entry")
    sha = digest(arrays)
    head = {"format": FORMAT, "state_version": int(state.get("state_version", 0)), "kinds": kinds,
            "sha256": sha, "extra": sorted(k[len(EXTRA_PREFIX):] for k in extra_arrays), **(meta or {})}
    head["file_sha256"] = _file_digest(extra_arrays, head)
    atomic_savez(Path(path), {**arrays, **extra_arrays, META_KEY: np.array(json.dumps(head, sort_keys=True))},
                 compressed=compressed)
    return sha


def load(path, expect_sha256: Optional[str] = None) -> Tuple[dict, dict, Dict[str, np.ndarray]]:
    """(state, meta, extra) from a file written by save(), verified whole; StateFileError otherwise."""
    path = Path(path)
    if not path.is_file():
        raise StateFileError(f"{path}: engine-state file not found")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # zipfile (CRC, truncation), zlib and numpy format errors
        raise StateFileError(f"{path}: not a readable engine-state archive ({type(exc).__name__}: {exc})") from None
    try:
        meta = json.loads(str(arrays.pop(META_KEY)))
    except Exception as exc:
        raise StateFileError(f"{path}: missing or unreadable {META_KEY} header ({exc})") from None
    if meta.get("format") != FORMAT:
        raise StateFileError(f"{path}: format {meta.get('format')!r}, expected {FORMAT!r}")
    extra_arrays = {k: arrays.pop(k) for k in list(arrays) if k.startswith(EXTRA_PREFIX)}
    kinds = meta.get("kinds") or {}
    if set(kinds) != set(arrays):
        raise StateFileError(f"{path}: arrays {sorted(set(arrays) ^ set(kinds))} do not match the header")
    if sorted(k[len(EXTRA_PREFIX):] for k in extra_arrays) != sorted(meta.get("extra", [])):
        raise StateFileError(f"{path}: extra arrays do not match the header")
    sha = digest(arrays)
    if sha != meta.get("sha256"):
        raise StateFileError(f"{path}: checksum mismatch (stored {meta.get('sha256')}, computed {sha}): corrupted")
    if "file_sha256" in meta and _file_digest(extra_arrays, meta) != meta["file_sha256"]:
        raise StateFileError(f"{path}: header or extra arrays altered (file checksum mismatch): corrupted")
    if expect_sha256 is not None and sha != expect_sha256:
        raise StateFileError(f"{path}: SHA-256 {sha} differs from the one expected ({expect_sha256}): "
                             f"the file belongs to another run or specimen")
    extra = {k[len(EXTRA_PREFIX):]: np.array(v) for k, v in extra_arrays.items()}
    return from_arrays(arrays, kinds), meta, extra
