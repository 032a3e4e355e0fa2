"""The specimen record: particles, cell, walls, material, contact history and provenance
(SpecimenRecord, ContactHistory), validated on construction, and the material names.

The record knows nothing of files: studies/specimen/format.py subclasses it as Specimen, the
record that saves, loads and compares itself by its file layout.

The file format that stores it is studies/specimen/format.py (the public module: import these
from there); docs/specimen_format.md describes both. Names: one spelling per quantity
(studies/core/parameters.py): the per-particle density is density_kg_m3, a wall's Young modulus
young_Pa, and the material dict uses MATERIAL_KEYS; the spellings of version-1 files
(LEGACY_MATERIAL_NAMES, a wall's E_Pa) are renamed on construction.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import subprocess
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from studies import REPO_ROOT

# Contact flag bits (ContactHistory.flags)
FLAG_SLIDING = 1        # contact was sliding (Coulomb limit active) at save time
FLAG_ROLLING_LIMIT = 2  # rolling moment was at its limit at save time

STRESS_CONVENTION = "compression-positive"


# The material dict: recommended names, and the names version-1 files used for them.
MATERIAL_KEYS = ("density_kg_m3", "young_Pa", "poisson_nu", "mu", "mu_static", "mu_dynamic", "restitution",
                 "stiffness_ratio", "mu_rolling", "wall_young_Pa")
LEGACY_MATERIAL_NAMES = {"density_kg_per_m3": "density_kg_m3", "E_Pa": "young_Pa", "nu": "poisson_nu",
                         "mu_s": "mu_static", "mu_d": "mu_dynamic", "r_k": "stiffness_ratio", "mu_r": "mu_rolling",
                         "wall_E_Pa": "wall_young_Pa"}

_PROVENANCE_KEYS = ("procedure", "parameters", "seed", "engine_version", "created_utc", "git_commit")


# --------------------------------------------------------------------------------------
# helpers


def _jsonable(obj: Any, where: str) -> Any:
    """Deep-copy obj into plain JSON types (tuples -> lists, numpy scalars -> python).

    Raises ValueError naming `where` for anything JSON cannot hold exactly (NaN, inf,
    objects)."""
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if not math.isfinite(v):
            raise ValueError(f"{where}: non-finite number {v!r} is not allowed (JSON content must be finite)")
        return v
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            if not isinstance(k, str):
                raise ValueError(f"{where}: keys must be strings, found {k!r}")
            out[k] = _jsonable(v, f"{where}[{k!r}]")
        return out
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist(), where)
    raise ValueError(f"{where}: value of type {type(obj).__name__} cannot be stored (use numbers, strings, lists, dicts)")


def _canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def _float_array(value: Any, name: str, shape: Tuple[int, ...]) -> np.ndarray:
    try:
        a = np.array(value, dtype="<f8", copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot convert to a float64 array ({exc})") from None
    if a.shape != shape:
        raise ValueError(f"{name}: shape must be {shape}, found {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"{name}: all values must be finite; found {a[tuple(bad)]!r} at index {tuple(int(b) for b in bad)}")
    return np.ascontiguousarray(a)


def _int_array(value: Any, name: str, shape: Tuple[int, ...], dtype: str = "<i8") -> np.ndarray:
    a = np.asarray(value)
    if a.size == 0 and int(np.prod(shape)) == 0:
        return np.zeros(shape, dtype=dtype)
    if not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.bool_)):
        ok = np.issubdtype(a.dtype, np.floating) and bool(np.all(np.isfinite(a))) and bool(np.all(a == np.round(a)))
        if not ok:
            raise ValueError(f"{name}: must hold integers, found dtype {a.dtype}")
    if a.shape != shape:
        raise ValueError(f"{name}: shape must be {shape}, found {a.shape}")
    info = np.iinfo(np.dtype(dtype))
    if a.size and (a.min() < info.min or a.max() > info.max):
        raise ValueError(f"{name}: values must fit in {np.dtype(dtype).name}")
    return np.ascontiguousarray(np.array(a, dtype=dtype, copy=True))


def _git_info(repo: Optional[str] = None) -> Tuple[Optional[str], Optional[bool]]:
    """(commit, dirty) of the repository holding this file, or (None, None). Read-only git."""
    repo = repo or str(REPO_ROOT)
    try:
        r = subprocess.run(["git", "-C", repo, "rev-parse", "--verify", "-q", "HEAD"], capture_output=True,
                           text=True, timeout=10)
        commit = r.stdout.strip()
        if r.returncode != 0 or len(commit) < 40 or any(ch not in "0123456789abcdef" for ch in commit):
            return None, None
        st = subprocess.run(["git", "-C", repo, "status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True, timeout=10)
        dirty = bool(st.stdout.strip()) if st.returncode == 0 else None
        return commit, dirty
    except (OSError, subprocess.SubprocessError):
        return None, None


def make_provenance(procedure: str, parameters: Optional[dict] = None, seed: Optional[int] = None,
                    engine_version: Optional[str] = None, *, repo: Optional[str] = None, **extra: Any) -> dict:
    """Provenance record: procedure name, its parameters, seed, engine version, creation time
    (UTC, ISO 8601) and the git commit of this repository if available (plus a dirty flag)."""
    if not isinstance(procedure, str) or not procedure:
        raise ValueError("procedure: must be a non-empty string")
    commit, dirty = _git_info(repo)
    prov = {
        "procedure": procedure,
        "parameters": dict(parameters or {}),
        "seed": seed,
        "engine_version": engine_version,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "git_commit": commit,
        "git_dirty": dirty,
    }
    prov.update(extra)
    return _jsonable(prov, "provenance")


def canonical_material(material: dict) -> dict:
    """The material dict with the names of MATERIAL_KEYS: the names of LEGACY_MATERIAL_NAMES
    (files written before the names were unified) are renamed, other keys kept; mu_static and
    mu_dynamic that are equal become one mu. Raises ValueError if both spellings of one
    quantity are given with different values."""
    out: Dict[str, Any] = {}
    for k, v in material.items():
        new = LEGACY_MATERIAL_NAMES.get(k, k)
        if new in out and out[new] != v:
            raise ValueError(f"material: {k!r} and {new!r} name the same quantity with different values "
                             f"({v!r}, {out[new]!r}); keep {new!r}")
        out[new] = v
    if "mu_static" in out and out.get("mu_dynamic", out["mu_static"]) == out["mu_static"] \
            and out.get("mu", out["mu_static"]) == out["mu_static"]:
        out["mu"] = out.pop("mu_static")
        out.pop("mu_dynamic", None)
    return out


def friction(material: dict, default: float = 0.5) -> Tuple[float, float]:
    """(mu_static, mu_dynamic) of a canonical material dict (mu when they are one value)."""
    mu_s = float(material.get("mu_static", material.get("mu", default)))
    return mu_s, float(material.get("mu_dynamic", material.get("mu", mu_s)))


# --------------------------------------------------------------------------------------
# data classes


@dataclasses.dataclass(eq=False)
class ContactHistory:
    """Contact history variables, one row per contact.

    i, j  : particle indices. j < 0 denotes wall number (-j - 1) of Specimen.walls.
    shift : integer image shift k (C,3): the partner is at x_j + H·k (k = 0 for walls).
    ft_N  : stored elastic tangential force on particle i, global frame (C,3).
    mr_Nm : stored elastic rolling moment on particle i, global frame (C,3).
    flags : bit field, FLAG_SLIDING | FLAG_ROLLING_LIMIT.
    """
    i: Any = dataclasses.field(default_factory=lambda: np.zeros(0, "<i8"))
    j: Any = dataclasses.field(default_factory=lambda: np.zeros(0, "<i8"))
    shift: Any = None
    ft_N: Any = None
    mr_Nm: Any = None
    flags: Any = None

    def __post_init__(self) -> None:
        c = int(np.asarray(self.i).size)
        self.i = _int_array(self.i, "contacts.i", (c,))
        self.j = _int_array(self.j, "contacts.j", (c,))
        self.shift = _int_array(np.zeros((c, 3)) if self.shift is None else self.shift, "contacts.shift", (c, 3), "<i4")
        self.ft_N = _float_array(np.zeros((c, 3)) if self.ft_N is None else self.ft_N, "contacts.ft_N", (c, 3))
        self.mr_Nm = _float_array(np.zeros((c, 3)) if self.mr_Nm is None else self.mr_Nm, "contacts.mr_Nm", (c, 3))
        self.flags = _int_array(np.zeros(c) if self.flags is None else self.flags, "contacts.flags", (c,), "<i4")

    def __len__(self) -> int:
        return int(self.i.size)


def _default_provenance() -> dict:
    return {"procedure": "unspecified"}


@dataclasses.dataclass(eq=False)
class SpecimenRecord:
    """A DEM specimen. Arrays are coerced to contiguous float64/int arrays and validated
    on construction (ValueError naming the field and the allowed range)."""
    positions_m: Any
    radii_m: Any
    cell_H_m: Any
    velocities_m_per_s: Any = None
    spins_rad_per_s: Any = None
    density_kg_m3: Any = None               # optional per-particle density; else material['density_kg_m3']
    periodic: Any = (True, True, True)      # periodic flag per axis
    cell_origin_m: Any = (0.0, 0.0, 0.0)    # the cell is {origin + H·s, s in [0,1)^3}
    cell_L_per_s: Any = None                # velocity gradient of the cell, Hdot = L·H
    stress_Pa: Any = None                   # optional (3,3), COMPRESSION-POSITIVE
    walls: List[dict] = dataclasses.field(default_factory=list)
    material: Dict[str, Any] = dataclasses.field(default_factory=dict)
    contacts: Optional[ContactHistory] = None
    provenance: Dict[str, Any] = dataclasses.field(default_factory=_default_provenance)

    WALL_KEYS = ("axis", "sense", "position_m", "velocity_m_per_s", "young_Pa", "no_slip", "name")
    LEGACY_WALL_KEYS = {"E_Pa": "young_Pa"}     # accepted on input, stored under the new name

    def __post_init__(self) -> None:
        self.validate()

    # ---------------------------------------------------------------- validation
    def validate(self) -> "SpecimenRecord":
        """Coerce and check every field; raises ValueError naming the field."""
        pos = np.asarray(self.positions_m)
        if pos.ndim != 2 or pos.shape[1:] != (3,):
            raise ValueError(f"positions_m: shape must be (N, 3), found {pos.shape}")
        n = pos.shape[0]
        if n < 1:
            raise ValueError("positions_m: a specimen needs at least one particle (N >= 1), found N = 0")
        self.positions_m = _float_array(pos, "positions_m", (n, 3))
        self.radii_m = _float_array(self.radii_m, "radii_m", (n,))
        if np.any(self.radii_m <= 0):
            k = int(np.argmax(self.radii_m <= 0))
            raise ValueError(f"radii_m: must be > 0 (allowed range (0, inf) m); found {self.radii_m[k]!r} at index {k}")
        self.velocities_m_per_s = _float_array(np.zeros((n, 3)) if self.velocities_m_per_s is None
                                               else self.velocities_m_per_s, "velocities_m_per_s", (n, 3))
        self.spins_rad_per_s = _float_array(np.zeros((n, 3)) if self.spins_rad_per_s is None
                                            else self.spins_rad_per_s, "spins_rad_per_s", (n, 3))
        if self.density_kg_m3 is not None:
            self.density_kg_m3 = _float_array(self.density_kg_m3, "density_kg_m3", (n,))
            if np.any(self.density_kg_m3 <= 0):
                k = int(np.argmax(self.density_kg_m3 <= 0))
                raise ValueError(f"density_kg_m3: must be > 0 (allowed range (0, inf) kg/m^3); "
                                 f"found {self.density_kg_m3[k]!r} at index {k}")
        H = _float_array(self.cell_H_m, "cell_H_m", (3, 3))
        norms = np.linalg.norm(H, axis=0)
        if np.any(norms == 0):
            raise ValueError(f"cell_H_m: column {int(np.argmin(norms))} is zero; the columns are the cell vectors "
                             "and must be linearly independent")
        det = float(np.linalg.det(H))
        if not abs(det) > 1e-12 * float(np.prod(norms)):
            raise ValueError(f"cell_H_m: singular or nearly singular (det H = {det:.6g}, product of column "
                             f"lengths {np.prod(norms):.6g}); allowed: |det H| > 1e-12 * product of column lengths")
        if det < 0:
            raise ValueError(f"cell_H_m: must be right-handed (det H > 0), found det H = {det:.6g}")
        self.cell_H_m = H
        self.cell_origin_m = _float_array(self.cell_origin_m, "cell_origin_m", (3,))
        per = np.asarray(self.periodic)
        if per.shape != (3,) or not all(isinstance(p, (bool, np.bool_)) or p in (0, 1) for p in per.tolist()):
            raise ValueError(f"periodic: must be three booleans (one per axis), found {self.periodic!r}")
        self.periodic = tuple(bool(p) for p in per.tolist())
        self.cell_L_per_s = _float_array(np.zeros((3, 3)) if self.cell_L_per_s is None else self.cell_L_per_s,
                                         "cell_L_per_s", (3, 3))
        if self.stress_Pa is not None:
            self.stress_Pa = _float_array(self.stress_Pa, "stress_Pa", (3, 3))
        # walls
        if not isinstance(self.walls, (list, tuple)):
            raise ValueError(f"walls: must be a list of dicts, found {type(self.walls).__name__}")
        walls = []
        for k, w in enumerate(self.walls):
            walls.append(self._check_wall(k, w))
        self.walls = walls
        # material and provenance
        if not isinstance(self.material, dict):
            raise ValueError(f"material: must be a dict, found {type(self.material).__name__}")
        self.material = canonical_material(_jsonable(self.material, "material"))   # written under the new names
        if not isinstance(self.provenance, dict):
            raise ValueError(f"provenance: must be a dict, found {type(self.provenance).__name__}")
        prov = _jsonable(self.provenance, "provenance")
        for key in _PROVENANCE_KEYS:
            prov.setdefault(key, {} if key == "parameters" else None)
        if not isinstance(prov["procedure"], str) or not prov["procedure"]:
            raise ValueError(f"provenance['procedure']: must be a non-empty string, found {prov['procedure']!r}")
        if not isinstance(prov["parameters"], dict):
            raise ValueError("provenance['parameters']: must be a dict")
        if prov["seed"] is not None and not isinstance(prov["seed"], int):
            raise ValueError(f"provenance['seed']: must be an int or None, found {prov['seed']!r}")
        self.provenance = prov
        # contacts
        if self.contacts is None:
            self.contacts = ContactHistory()
        elif isinstance(self.contacts, dict):
            self.contacts = ContactHistory(**self.contacts)
        elif not isinstance(self.contacts, ContactHistory):
            raise ValueError(f"contacts: must be a ContactHistory or dict, found {type(self.contacts).__name__}")
        else:
            self.contacts.__post_init__()
        c = self.contacts
        nw = len(self.walls)
        if len(c):
            if np.any((c.i < 0) | (c.i >= n)):
                k = int(np.argmax((c.i < 0) | (c.i >= n)))
                raise ValueError(f"contacts.i: particle index must be in [0, {n - 1}], found {int(c.i[k])} at row {k}")
            if np.any((c.j < -nw) | (c.j >= n)):
                k = int(np.argmax((c.j < -nw) | (c.j >= n)))
                raise ValueError(f"contacts.j: must be a particle index in [0, {n - 1}] or a wall code in [-{nw}, -1] "
                                 f"(wall k is coded -k-1), found {int(c.j[k])} at row {k}")
            self_pair = (c.i == c.j) & np.all(c.shift == 0, axis=1)
            if np.any(self_pair):
                raise ValueError(f"contacts: row {int(np.argmax(self_pair))} pairs a particle with itself without an image shift")
            nonper = [a for a in range(3) if not self.periodic[a]]
            if nonper and np.any(c.shift[:, nonper] != 0):
                raise ValueError(f"contacts.shift: must be 0 on non-periodic axes {nonper}")
            wall_rows = c.j < 0
            if np.any(c.shift[wall_rows] != 0):
                raise ValueError("contacts.shift: must be 0 for particle-wall contacts")
            if np.any(c.flags < 0):
                raise ValueError("contacts.flags: must be >= 0 (bit field)")
        return self

    def _check_wall(self, k: int, w: Any) -> dict:
        where = f"walls[{k}]"
        if not isinstance(w, dict):
            raise ValueError(f"{where}: must be a dict, found {type(w).__name__}")
        for old, new in self.LEGACY_WALL_KEYS.items():
            if old in w:
                if new in w:
                    raise ValueError(f"{where}: both '{old}' and '{new}' given; use '{new}'")
                w = {(new if k == old else k): v for k, v in w.items()}
        unknown = set(w) - set(self.WALL_KEYS)
        if unknown:
            raise ValueError(f"{where}: unknown keys {sorted(unknown)}; allowed {list(self.WALL_KEYS)}")
        for req in ("axis", "position_m"):
            if req not in w:
                raise ValueError(f"{where}: missing required key '{req}'")
        axis = w["axis"]
        if isinstance(axis, bool) or not isinstance(axis, (int, np.integer)) or int(axis) not in (0, 1, 2):
            raise ValueError(f"{where}['axis']: must be 0, 1 or 2 (the wall normal axis), found {axis!r}")
        axis = int(axis)
        if self.periodic[axis]:
            raise ValueError(f"{where}['axis']: the cell is periodic on axis {axis}; a wall needs a non-periodic axis")
        sense = w.get("sense", 0)
        if isinstance(sense, bool) or not isinstance(sense, (int, np.integer)) or int(sense) not in (-1, 0, 1):
            raise ValueError(f"{where}['sense']: must be -1, 0 or +1 (side facing the particles; 0 = both), found {sense!r}")
        pos = _float_array(w["position_m"], f"{where}['position_m']", ())
        vel = _float_array(w.get("velocity_m_per_s", (0.0, 0.0, 0.0)), f"{where}['velocity_m_per_s']", (3,))
        E = _float_array(w.get("young_Pa", 0.0) if w.get("young_Pa") is not None else 0.0, f"{where}['young_Pa']", ())
        if E < 0:
            raise ValueError(f"{where}['young_Pa']: must be >= 0 Pa (0 = not specified), found {float(E)!r}")
        ns = w.get("no_slip", False)
        if not isinstance(ns, (bool, np.bool_)):
            raise ValueError(f"{where}['no_slip']: must be a bool, found {ns!r}")
        name = w.get("name", "")
        if not isinstance(name, str):
            raise ValueError(f"{where}['name']: must be a string, found {name!r}")
        return {"axis": axis, "sense": int(sense), "position_m": float(pos), "velocity_m_per_s": tuple(float(v) for v in vel),
                "young_Pa": float(E), "no_slip": bool(ns), "name": name}

    # ---------------------------------------------------------------- derived
    @property
    def n_particles(self) -> int:
        return int(self.radii_m.size)

    def effective_box(self) -> Tuple[np.ndarray, np.ndarray, str]:
        """(origin, M, basis): the region the specimen occupies, as origin + M·s, s in [0,1]^3.

        Periodic axes take H's column. A non-periodic axis bounded by two walls with that
        normal uses the wall gap: column = (x_max - x_min)·e_axis, origin[axis] = x_min.
        A non-periodic axis without two walls keeps H's column and the cell origin."""
        M = self.cell_H_m.copy()
        origin = self.cell_origin_m.copy()
        notes = []
        for a in range(3):
            if self.periodic[a]:
                continue
            xs = [w["position_m"] for w in self.walls if w["axis"] == a]
            if len(xs) >= 2:
                lo, hi = min(xs), max(xs)
                if hi <= lo:
                    raise ValueError(f"walls on axis {a}: zero gap between walls ({lo} m)")
                M[:, a] = 0.0
                M[a, a] = hi - lo
                # keep the other coordinates of the origin, move along the wall axis only
                origin[a] = lo
                notes.append(f"axis {a}: wall gap {hi - lo:.6g} m")
            else:
                notes.append(f"axis {a}: non-periodic without two walls, H column used")
        basis = "|det H| (periodic cell)" if not notes else "|det M| with " + "; ".join(notes)
        return origin, M, basis

    def summary(self) -> dict:
        """N, volumes, void ratio e = V_void / V_solid, porosity, particle-size statistics."""
        origin, M, basis = self.effective_box()
        V = abs(float(np.linalg.det(M)))
        d = 2.0 * self.radii_m
        vs = float(np.sum(np.pi / 6.0 * d ** 3))
        order = np.argsort(d)
        ds = d[order]
        cm = np.cumsum(ds ** 3) / np.sum(ds ** 3)

        def d_mass(p: float) -> float:  # smallest d with mass fraction passing >= p
            return float(ds[min(int(np.searchsorted(cm, p - 1e-12)), ds.size - 1)])

        d10, d50, d60 = d_mass(0.10), d_mass(0.50), d_mass(0.60)
        out = {
            "n_particles": self.n_particles,
            "periodic": list(self.periodic),
            "volume_m3": V,
            "volume_basis": basis,
            "solid_volume_m3": vs,
            "void_ratio": (V - vs) / vs,
            "porosity": (V - vs) / V,
            "d_min_m": float(ds[0]),
            "d_max_m": float(ds[-1]),
            "d_mean_number_m": float(np.mean(d)),
            "d_std_number_m": float(np.std(d)),
            "d10_mass_m": d10,
            "d50_mass_m": d50,
            "d60_mass_m": d60,
            "uniformity_Uc": d60 / d10,
            "n_walls": len(self.walls),
            "n_contacts": len(self.contacts),
            "procedure": self.provenance.get("procedure"),
        }
        if self.stress_Pa is not None:
            out["mean_stress_Pa_compression_positive"] = float(np.trace(self.stress_Pa) / 3.0)
        return out
