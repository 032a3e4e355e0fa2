"""Versioned, self-describing specimen files (format "dem-specimen").

A specimen is everything needed to restart a DEM run from a prepared packing:
particles, the cell, rigid walls, material/law parameters, contact history and
provenance. See docs/specimen_format.md for the full description.

Container: one ``.npz`` file (numpy zip, read with ``allow_pickle=False``) that holds
numeric arrays under fixed names plus a JSON header in the array ``__meta__``.
The header names the format and its integer ``format_version``, lists every array
with dtype and shape, and carries a SHA-256 checksum over the arrays (fixed key
order) and the JSON-valued content (material, provenance, wall names).

Conventions (docs/CONVENTIONS.md): SI units; the cell matrix H has the cell
vectors as **columns** (as YADE's ``O.cell.hSize``); stresses stored here are
**compression-positive** (YADE is tension-positive; studies.interop.yade_io converts).

Public API (the record itself is studies/specimen/record.py; Specimen adds its file here)
----------
Specimen (dataclass)            .save(path), Specimen.load(path), .summary(),
                                .validate(), .equals(other), .effective_box()
ContactHistory (dataclass)      i, j, shift, ft_N, mr_Nm, flags
save_specimen(spec, path)       atomic write (temp file in the same folder, fsync, os.replace)
load_specimen(path)             verify format, version (migrating old ones), checksum
read_meta(path)                 the JSON header only
make_provenance(procedure, parameters=None, seed=None, engine_version=None)
canonical_material(material), friction(material)   the material dict under the names below
SpecimenFileError, UnsupportedVersionError
FORMAT_NAME, FORMAT_VERSION, supported_versions()
describe(path)                  summary, material and provenance as JSON (`-m studies.specimen inspect`)

Names: one spelling per quantity (studies.core.parameters): the per-particle density array is
density_kg_m3, a wall's Young modulus young_Pa, and the material dict uses MATERIAL_KEYS.
Version 1 files (density_kg_per_m3, wall_E_Pa and the material names of LEGACY_MATERIAL_NAMES)
are migrated on load (1 -> 2); files are written as version 2.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import io
import json
import os
import struct
import tempfile
import zipfile
from typing import Any, Callable, Dict, Tuple

import numpy as np

from studies.specimen.record import (FLAG_ROLLING_LIMIT, FLAG_SLIDING, LEGACY_MATERIAL_NAMES, MATERIAL_KEYS,
                                     STRESS_CONVENTION, ContactHistory, SpecimenRecord, _canonical_json,
                                     canonical_material, friction, make_provenance)

__all__ = ["ContactHistory", "FLAG_ROLLING_LIMIT", "FLAG_SLIDING", "FORMAT_NAME", "FORMAT_VERSION",
           "LEGACY_MATERIAL_NAMES", "MATERIAL_KEYS", "STRESS_CONVENTION", "Specimen", "SpecimenFileError",
           "UnsupportedVersionError", "canonical_material", "friction", "load_specimen", "make_provenance",
           "read_meta", "save_specimen", "supported_versions"]

FORMAT_NAME = "dem-specimen"
FORMAT_VERSION = 2
META_KEY = "__meta__"

# Array layout of the current version: name -> (dtype, shape template).
# 'N' particles, 'W' walls, 'C' contacts.
_LAYOUT: Dict[str, Tuple[str, Tuple[Any, ...]]] = {
    "positions_m": ("<f8", ("N", 3)),
    "radii_m": ("<f8", ("N",)),
    "velocities_m_per_s": ("<f8", ("N", 3)),
    "spins_rad_per_s": ("<f8", ("N", 3)),
    "density_kg_m3": ("<f8", ("N",)),  # optional
    "cell_H_m": ("<f8", (3, 3)),
    "cell_origin_m": ("<f8", (3,)),
    "cell_periodic": ("|b1", (3,)),
    "cell_L_per_s": ("<f8", (3, 3)),
    "stress_Pa": ("<f8", (3, 3)),  # optional, compression-positive
    "wall_axis": ("<i8", ("W",)),
    "wall_sense": ("<i8", ("W",)),
    "wall_position_m": ("<f8", ("W",)),
    "wall_velocity_m_per_s": ("<f8", ("W", 3)),
    "wall_young_Pa": ("<f8", ("W",)),
    "wall_no_slip": ("|b1", ("W",)),
    "contact_i": ("<i8", ("C",)),
    "contact_j": ("<i8", ("C",)),
    "contact_shift": ("<i4", ("C", 3)),
    "contact_ft_N": ("<f8", ("C", 3)),
    "contact_mr_Nm": ("<f8", ("C", 3)),
    "contact_flags": ("<i4", ("C",)),
}
_RENAMED_V1 = {"density_kg_per_m3": "density_kg_m3", "wall_E_Pa": "wall_young_Pa"}   # arrays, 1 -> 2


@dataclasses.dataclass(eq=False)
class Specimen(SpecimenRecord):
    """The specimen record (studies.specimen.record.SpecimenRecord) with its file: save, load, and
    equality as the file stores it."""

    def equals(self, other: "Specimen") -> bool:
        """Bitwise equality of all arrays and equality of all JSON content."""
        if not isinstance(other, SpecimenRecord):
            return False
        a, b = _to_arrays(self), _to_arrays(other)   # the file layout decides equality
        if set(a) != set(b):
            return False
        for k in a:
            if a[k].dtype != b[k].dtype or a[k].shape != b[k].shape or a[k].tobytes() != b[k].tobytes():
                return False
        return _json_part(self) == _json_part(other)

    def save(self, path: str) -> str:
        return save_specimen(self, path)

    @classmethod
    def load(cls, path: str) -> "Specimen":
        return load_specimen(path)


class SpecimenFileError(Exception):
    """A specimen file could not be read: missing, truncated, corrupted or invalid."""


class UnsupportedVersionError(SpecimenFileError):
    """The file's format_version is newer than, or unknown to, this reader."""


# --------------------------------------------------------------------------------------
# (de)serialisation


def _to_arrays(spec: Specimen) -> Dict[str, np.ndarray]:
    spec.validate()
    w = spec.walls
    c = spec.contacts
    arrays = {
        "positions_m": spec.positions_m,
        "radii_m": spec.radii_m,
        "velocities_m_per_s": spec.velocities_m_per_s,
        "spins_rad_per_s": spec.spins_rad_per_s,
        "cell_H_m": spec.cell_H_m,
        "cell_origin_m": spec.cell_origin_m,
        "cell_periodic": np.array(spec.periodic, dtype="|b1"),
        "cell_L_per_s": spec.cell_L_per_s,
        "wall_axis": np.array([x["axis"] for x in w], dtype="<i8"),
        "wall_sense": np.array([x["sense"] for x in w], dtype="<i8"),
        "wall_position_m": np.array([x["position_m"] for x in w], dtype="<f8"),
        "wall_velocity_m_per_s": np.array([x["velocity_m_per_s"] for x in w], dtype="<f8").reshape(len(w), 3),
        "wall_young_Pa": np.array([x["young_Pa"] for x in w], dtype="<f8"),
        "wall_no_slip": np.array([x["no_slip"] for x in w], dtype="|b1"),
        "contact_i": c.i,
        "contact_j": c.j,
        "contact_shift": c.shift,
        "contact_ft_N": c.ft_N,
        "contact_mr_Nm": c.mr_Nm,
        "contact_flags": c.flags,
    }
    if spec.density_kg_m3 is not None:
        arrays["density_kg_m3"] = spec.density_kg_m3
    if spec.stress_Pa is not None:
        arrays["stress_Pa"] = spec.stress_Pa
    return {k: np.ascontiguousarray(v, dtype=_LAYOUT[k][0]) for k, v in arrays.items()}


def _json_part(spec: Specimen) -> dict:
    """The JSON-valued content covered by the checksum."""
    return {"material": spec.material, "provenance": spec.provenance,
            "wall_names": [w["name"] for w in spec.walls]}


def _checksum(arrays: Dict[str, np.ndarray], content: dict) -> str:
    """SHA-256 over the arrays in sorted key order (name, dtype, shape, raw C-order bytes)
    followed by the canonical JSON of the content (material, provenance, wall names)."""
    h = hashlib.sha256()
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode("utf-8") + b"\0")
        h.update(a.dtype.str.encode("ascii") + b"\0")
        h.update(repr(tuple(int(s) for s in a.shape)).encode("ascii") + b"\0")
        h.update(a.tobytes(order="C"))
    h.update(b"content\0")
    h.update(_canonical_json(content).encode("utf-8"))
    return h.hexdigest()


def _build_meta(arrays: Dict[str, np.ndarray], content: dict) -> dict:
    return {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "arrays": {k: {"dtype": arrays[k].dtype.str, "shape": list(arrays[k].shape)} for k in sorted(arrays)},
        "checksum": {"algorithm": "sha256",
                     "scope": "arrays in sorted key order (name, dtype, shape, C-order bytes), then canonical "
                              "JSON of {material, provenance, wall_names}",
                     "hexdigest": _checksum(arrays, content)},
        **content,
        "conventions": {
            "units": "SI (m, kg, s, Pa, N, N*m)",
            "stress": "stress_Pa is COMPRESSION-POSITIVE (YADE is tension-positive)",
            "cell": "columns of cell_H_m are the cell vectors (as YADE O.cell.hSize); Hdot = L*H",
            "contacts": "partner of contact c is x_j + H*shift; j<0 is wall (-j-1); ft_N, mr_Nm act on particle i",
        },
        "written_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "writer": "studies.specimen_io",   # the writer as first recorded in every file's meta (kept)
    }


def _write_npz(fh, arrays: Dict[str, np.ndarray]) -> None:
    """Write the archive to an open binary file (separate function so tests can inject failures)."""
    np.savez_compressed(fh, **arrays)


def _fsync_dir(folder: str) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def save_specimen(spec: Specimen, path: str) -> str:
    """Write spec to path atomically: temp file in the same folder, fsync, os.replace.

    If anything fails before os.replace, the temp file is removed and a previous file
    at `path` is left untouched. Returns the absolute path written."""
    if not isinstance(spec, Specimen):
        raise TypeError(f"spec: expected a Specimen, found {type(spec).__name__}")
    arrays = _to_arrays(spec)
    content = _json_part(spec)
    meta = _build_meta(arrays, content)
    payload = dict(arrays)
    payload[META_KEY] = np.array([json.dumps(meta, sort_keys=True, allow_nan=False)])
    path = os.path.abspath(os.fspath(path))
    folder = os.path.dirname(path)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as fh:
            fd = -1
            _write_npz(fh, payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        tmp = None
        _fsync_dir(folder)
    finally:
        if fd != -1:
            os.close(fd)
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return path


# --------------------------------------------------------------------------------------
# versions and migration

def _upgrade_0_to_1(arrays: Dict[str, np.ndarray], meta: dict) -> Tuple[Dict[str, np.ndarray], dict]:
    """Version 0 is the pre-format interchange packing of docs/CONVENTIONS.md: an .npz
    with positions_m, radii_m, cell_H_m and optional velocities_m_per_s, spins_rad_per_s,
    no header. It is taken as a fully periodic cell with no walls, contacts or material."""
    n = arrays["radii_m"].shape[0] if arrays["radii_m"].ndim == 1 else -1
    out = {
        "positions_m": arrays["positions_m"],
        "radii_m": arrays["radii_m"],
        "velocities_m_per_s": arrays.get("velocities_m_per_s", np.zeros((max(n, 0), 3))),
        "spins_rad_per_s": arrays.get("spins_rad_per_s", np.zeros((max(n, 0), 3))),
        "cell_H_m": arrays["cell_H_m"],
        "cell_origin_m": np.zeros(3),
        "cell_periodic": np.ones(3, dtype=bool),
        "cell_L_per_s": np.zeros((3, 3)),
    }
    meta = dict(meta)
    meta["format_version"] = 1
    meta["material"] = {}
    meta["wall_names"] = []
    meta["provenance"] = {"procedure": "legacy-interchange-v0",
                          "parameters": {"note": "migrated from a version-0 interchange packing (no header, no checksum)"}}
    return out, meta


def _upgrade_1_to_2(arrays: Dict[str, np.ndarray], meta: dict) -> Tuple[Dict[str, np.ndarray], dict]:
    """Version 2 spells each quantity once (studies.core.parameters): the arrays density_kg_per_m3 and
    wall_E_Pa become density_kg_m3 and wall_young_Pa, the material dict takes MATERIAL_KEYS."""
    out = {_RENAMED_V1.get(k, k): v for k, v in arrays.items()}
    meta = dict(meta)
    meta["format_version"] = 2
    meta["material"] = canonical_material(meta.get("material") or {})
    return out, meta


_V0_KEYS = ("positions_m", "radii_m", "cell_H_m", "velocities_m_per_s", "spins_rad_per_s")

# from_version -> function(arrays, meta) -> (arrays, meta) at from_version + 1
UPGRADERS: Dict[int, Callable[[Dict[str, np.ndarray], dict], Tuple[Dict[str, np.ndarray], dict]]] = {
    0: _upgrade_0_to_1,
    1: _upgrade_1_to_2,
}


def supported_versions() -> Tuple[int, ...]:
    """Versions this reader loads: the current one and every one with an upgrade chain to it."""
    ok = {FORMAT_VERSION}
    for v in sorted(UPGRADERS, reverse=True):
        if v + 1 in ok:
            ok.add(v)
    return tuple(sorted(ok))


# --------------------------------------------------------------------------------------
# loading

def _read_archive(path: str) -> Dict[str, np.ndarray]:
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise SpecimenFileError(f"{path}: file not found") from None
    except OSError as exc:
        raise SpecimenFileError(f"{path}: cannot read file ({exc})") from exc
    if len(raw) == 0:
        raise SpecimenFileError(f"{path}: file is empty (0 bytes)")
    try:
        zf = zipfile.ZipFile(io.BytesIO(raw))
    except Exception as exc:  # any failure to parse the zip structure means a damaged file
        raise SpecimenFileError(f"{path}: not a readable zip/npz archive, probably truncated or not a specimen "
                                f"file ({type(exc).__name__}: {exc}; {len(raw)} bytes)") from exc
    # zipfile stops reading the central directory when its byte size runs out, so a damaged
    # entry length can silently hide members: compare with the end record's entry count.
    eocd = raw.rfind(b"PK\x05\x06")
    if eocd >= 0 and len(raw) - eocd >= 22:
        total = struct.unpack_from("<H", raw, eocd + 10)[0]
        if total != 0xFFFF and total != len(zf.infolist()):
            raise SpecimenFileError(f"{path}: corrupted archive, the central directory lists {len(zf.infolist())} "
                                    f"members but the end record says {total}")
    try:
        bad = zf.testzip()
    except Exception as exc:  # zlib.error, BadZipFile, RuntimeError (flag bits), ...
        raise SpecimenFileError(f"{path}: corrupted archive, a member fails to decompress "
                                f"({type(exc).__name__}: {exc})") from exc
    if bad is not None:
        raise SpecimenFileError(f"{path}: corrupted archive, CRC-32 mismatch in member '{bad}'")
    arrays: Dict[str, np.ndarray] = {}
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            for key in npz.files:
                arrays[key] = np.array(npz[key])
    except ValueError as exc:
        raise SpecimenFileError(f"{path}: an array could not be read without pickle or is malformed ({exc})") from exc
    except Exception as exc:
        raise SpecimenFileError(f"{path}: corrupted archive ({type(exc).__name__}: {exc})") from exc
    return arrays


def _parse_meta(path: str, arrays: Dict[str, np.ndarray]) -> dict:
    m = arrays.pop(META_KEY)
    try:
        text = str(m.reshape(-1)[0]) if m.dtype.kind == "U" else bytes(m.reshape(-1)).decode("utf-8")
        meta = json.loads(text)
    except (ValueError, IndexError, UnicodeDecodeError) as exc:
        raise SpecimenFileError(f"{path}: header '{META_KEY}' is not valid JSON ({exc})") from exc
    if not isinstance(meta, dict):
        raise SpecimenFileError(f"{path}: header '{META_KEY}' is not a JSON object")
    return meta


def read_meta(path: str) -> dict:
    """The JSON header of a specimen file (after integrity checks of the archive)."""
    arrays = _read_archive(path)
    if META_KEY not in arrays:
        raise SpecimenFileError(f"{path}: no '{META_KEY}' header (a version-0 interchange packing or not a specimen file)")
    return _parse_meta(path, arrays)


def _check_layout(path: str, arrays: Dict[str, np.ndarray], meta: dict) -> None:
    listed = meta.get("arrays")
    if not isinstance(listed, dict):
        raise SpecimenFileError(f"{path}: header has no 'arrays' table")
    missing = sorted(set(listed) - set(arrays))
    extra = sorted(set(arrays) - set(listed))
    if missing:
        raise SpecimenFileError(f"{path}: arrays listed in the header are missing from the archive: {missing}")
    if extra:
        raise SpecimenFileError(f"{path}: archive holds arrays not listed in the header: {extra}")
    for k, desc in listed.items():
        a = arrays[k]
        if a.dtype.str != desc.get("dtype") or list(a.shape) != list(desc.get("shape", [])):
            raise SpecimenFileError(f"{path}: array '{k}' is {a.dtype.str}{list(a.shape)}, header says "
                                    f"{desc.get('dtype')}{desc.get('shape')}")


def load_specimen(path: str) -> Specimen:
    """Load and verify a specimen file; returns a new Specimen or raises SpecimenFileError.

    Checks, in order: archive integrity (zip structure and CRC-32), header, format name,
    format_version (older supported versions are migrated through UPGRADERS; newer or
    unknown ones raise UnsupportedVersionError), array table, SHA-256 checksum, and the
    field validation of Specimen. Nothing is returned unless every check passes."""
    path = os.fspath(path)
    arrays = _read_archive(path)
    if META_KEY not in arrays:
        # version 0 only if the archive holds exactly the interchange keys (and nothing that
        # could be a damaged header): a corrupted member name must not pass as a legacy file
        if {"positions_m", "radii_m", "cell_H_m"} <= set(arrays) <= set(_V0_KEYS):
            meta: dict = {"format": FORMAT_NAME, "format_version": 0}
        else:
            raise SpecimenFileError(f"{path}: not a specimen file (no '{META_KEY}' header and not a version-0 "
                                    f"interchange packing, whose arrays are {list(_V0_KEYS)}; arrays found: "
                                    f"{sorted(arrays)})")
    else:
        meta = _parse_meta(path, arrays)
    if meta.get("format") != FORMAT_NAME:
        raise SpecimenFileError(f"{path}: format is {meta.get('format')!r}, expected {FORMAT_NAME!r}")
    version = meta.get("format_version")
    supported = supported_versions()
    if isinstance(version, bool) or not isinstance(version, int) or version not in supported:
        newer = isinstance(version, int) and not isinstance(version, bool) and version > FORMAT_VERSION
        raise UnsupportedVersionError(
            f"{path}: format_version {version!r} is {'newer than this reader' if newer else 'not supported'}; "
            f"supported versions: {list(supported)} (current {FORMAT_VERSION})")
    if version >= 1:
        _check_layout(path, arrays, meta)
        content = {"material": meta.get("material"), "provenance": meta.get("provenance"),
                   "wall_names": meta.get("wall_names")}
        want = (meta.get("checksum") or {}).get("hexdigest")
        if (meta.get("checksum") or {}).get("algorithm") != "sha256" or not want:
            raise SpecimenFileError(f"{path}: header has no sha256 checksum")
        try:
            got = _checksum(arrays, content)
        except (TypeError, ValueError) as exc:
            raise SpecimenFileError(f"{path}: checksum could not be computed ({exc})") from exc
        if got != want:
            raise SpecimenFileError(f"{path}: checksum mismatch (sha256 of content {got[:16]}..., header says "
                                    f"{want[:16]}...): the file is corrupted or was modified")
    v = version
    while v < FORMAT_VERSION:
        arrays, meta = UPGRADERS[v](arrays, meta)
        v += 1
        mig = meta.setdefault("provenance", {}).setdefault("format_migrations", [])
        mig.append(f"{v - 1}->{v}")
    try:
        return _from_arrays(arrays, meta)
    except (ValueError, KeyError, TypeError) as exc:
        raise SpecimenFileError(f"{path}: content is invalid ({exc})") from exc


def _from_arrays(arrays: Dict[str, np.ndarray], meta: dict) -> Specimen:
    names = meta.get("wall_names") or []
    nw = int(arrays["wall_axis"].size) if "wall_axis" in arrays else 0
    if len(names) not in (0, nw):
        raise ValueError(f"wall_names: {len(names)} names for {nw} walls")
    walls = []
    for k in range(nw):
        walls.append({
            "axis": int(arrays["wall_axis"][k]),
            "sense": int(arrays["wall_sense"][k]),
            "position_m": float(arrays["wall_position_m"][k]),
            "velocity_m_per_s": tuple(float(x) for x in arrays["wall_velocity_m_per_s"][k]),
            "young_Pa": float(arrays["wall_young_Pa"][k]),
            "no_slip": bool(arrays["wall_no_slip"][k]),
            "name": names[k] if names else "",
        })
    contacts = None
    if "contact_i" in arrays:
        contacts = ContactHistory(i=arrays["contact_i"], j=arrays["contact_j"], shift=arrays["contact_shift"],
                                  ft_N=arrays["contact_ft_N"], mr_Nm=arrays["contact_mr_Nm"],
                                  flags=arrays["contact_flags"])
    return Specimen(
        positions_m=arrays["positions_m"],
        radii_m=arrays["radii_m"],
        cell_H_m=arrays["cell_H_m"],
        velocities_m_per_s=arrays.get("velocities_m_per_s"),
        spins_rad_per_s=arrays.get("spins_rad_per_s"),
        density_kg_m3=arrays.get("density_kg_m3"),
        periodic=tuple(bool(x) for x in arrays["cell_periodic"]),
        cell_origin_m=arrays.get("cell_origin_m", np.zeros(3)),
        cell_L_per_s=arrays.get("cell_L_per_s"),
        stress_Pa=arrays.get("stress_Pa"),
        walls=walls,
        material=meta.get("material") or {},
        contacts=contacts,
        provenance=meta.get("provenance") or {"procedure": "unspecified"},
    )


def describe(path: str) -> str:
    """Summary, material and provenance of a specimen file as JSON (`python3 -m studies.specimen
    inspect FILE`: the package's command line, since running this module with -m would load it twice)."""
    spec = load_specimen(path)
    return json.dumps({"summary": spec.summary(), "material": spec.material, "provenance": spec.provenance},
                      indent=2, sort_keys=True)
