"""Legacy VTK (.vtk) export of sphere packings and of the cell, readable by ParaView.

* spheres: POLYDATA, one vertex per particle; POINT_DATA: `radius` (m), `velocity`
  (m/s), `spin` (rad/s) and any extra per-particle scalars or 3-vectors. In ParaView use
  the Glyph filter: glyph type Sphere, Scale Array `radius`, scale factor 2 (the glyph
  source has radius 0.5), Scale Mode "scalar".
* cell: UNSTRUCTURED_GRID with 8 points and one VTK_HEXAHEDRON (type 12), the
  parallelepiped origin + H·s, s in [0,1]^3 (H columns = cell vectors). For a specimen
  with walls, the extent along a wall-bounded axis is the wall gap (Specimen.effective_box).

Format: "# vtk DataFile Version 3.0", ASCII or BINARY (big-endian, as the legacy format
requires). Floats are written as float64 ("double"); ASCII uses 17 significant digits so
values read back exactly.

API
---
write_spheres_vtk(path, positions_m, radii_m, velocities_m_per_s=None, spins_rad_per_s=None,
                  scalars=None, vectors=None, binary=False, title=...) -> path
write_cell_vtk(path, H_m, origin_m=(0,0,0), binary=False, title=...) -> path
export_specimen_vtk(spec, basename, binary=False, scalars=None) -> (spheres_path, cell_path)
read_legacy_vtk(path) -> dict   (minimal reader for the files written here; used by tests)
"""
from __future__ import annotations

import os
import re
import tempfile
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

# VTK_HEXAHEDRON point order: bottom face (0,1,2,3) counter-clockwise, then top (4,5,6,7)
_HEX_S = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                   [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=float)
VTK_HEXAHEDRON = 12


def _check_name(name: str, what: str) -> None:
    if not _NAME_RE.match(name):
        raise ValueError(f"{what} name {name!r}: legacy VTK names must match [A-Za-z_][A-Za-z0-9_]* (no spaces)")


class _Writer:
    def __init__(self, binary: bool):
        self.binary = binary
        self.parts: list = []

    def line(self, text: str) -> None:
        self.parts.append((text + "\n").encode("ascii"))

    def floats(self, a: np.ndarray, per_line: int) -> None:
        a = np.ascontiguousarray(a, dtype=float)
        if self.binary:
            self.parts.append(a.astype(">f8").tobytes())
            self.parts.append(b"\n")
        else:
            flat = a.reshape(-1, per_line)
            self.parts.append("".join(" ".join(f"{v:.17g}" for v in row) + "\n" for row in flat).encode("ascii"))

    def ints(self, a: np.ndarray, per_line: int) -> None:
        a = np.ascontiguousarray(a, dtype=np.int64)
        if self.binary:
            self.parts.append(a.astype(">i4").tobytes())
            self.parts.append(b"\n")
        else:
            flat = a.reshape(-1, per_line)
            self.parts.append("".join(" ".join(str(int(v)) for v in row) + "\n" for row in flat).encode("ascii"))

    def write(self, path: str) -> str:
        path = os.path.abspath(os.fspath(path))
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), prefix="." + os.path.basename(path) + ".", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                for p in self.parts:
                    fh.write(p)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            os.replace(tmp, path)
            tmp = None
        finally:
            if tmp is not None and os.path.exists(tmp):
                os.unlink(tmp)
        return path


def _header(w: _Writer, title: str, dataset: str) -> None:
    title = title.replace("\n", " ")[:255]
    w.line("# vtk DataFile Version 3.0")
    w.line(title)
    w.line("BINARY" if w.binary else "ASCII")
    w.line(f"DATASET {dataset}")


def write_spheres_vtk(path: str, positions_m, radii_m, velocities_m_per_s=None, spins_rad_per_s=None,
                      scalars: Optional[Dict[str, Sequence[float]]] = None,
                      vectors: Optional[Dict[str, Sequence[Sequence[float]]]] = None,
                      binary: bool = False, title: str = "DEM spheres (SI units; stresses compression-positive)") -> str:
    """Write spheres as VTK PolyData vertices with point data. Returns the path."""
    x = np.asarray(positions_m, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions_m: shape must be (N, 3), found {x.shape}")
    n = x.shape[0]
    r = np.asarray(radii_m, dtype=float).reshape(-1)
    if r.shape != (n,):
        raise ValueError(f"radii_m: shape must be ({n},), found {r.shape}")
    vecs: Dict[str, np.ndarray] = {}
    if velocities_m_per_s is not None:
        vecs["velocity"] = np.asarray(velocities_m_per_s, dtype=float)
    if spins_rad_per_s is not None:
        vecs["spin"] = np.asarray(spins_rad_per_s, dtype=float)
    for k, v in (vectors or {}).items():
        vecs[k] = np.asarray(v, dtype=float)
    scal: Dict[str, np.ndarray] = {"radius": r}
    for k, v in (scalars or {}).items():
        scal[k] = np.asarray(v, dtype=float).reshape(-1)
    for k, v in vecs.items():
        _check_name(k, "vector")
        if v.shape != (n, 3):
            raise ValueError(f"vector '{k}': shape must be ({n}, 3), found {v.shape}")
    for k, v in scal.items():
        _check_name(k, "scalar")
        if v.shape != (n,):
            raise ValueError(f"scalar '{k}': shape must be ({n},), found {v.shape}")
    if set(vecs) & set(scal):
        raise ValueError(f"names used both as scalar and vector: {sorted(set(vecs) & set(scal))}")
    w = _Writer(binary)
    _header(w, title, "POLYDATA")
    w.line(f"POINTS {n} double")
    w.floats(x, 3)
    w.line(f"VERTICES {n} {2 * n}")
    w.ints(np.column_stack([np.ones(n, dtype=np.int64), np.arange(n)]), 2)
    w.line(f"POINT_DATA {n}")
    for k, v in scal.items():
        w.line(f"SCALARS {k} double 1")
        w.line("LOOKUP_TABLE default")
        w.floats(v, 1)
    for k, v in vecs.items():
        w.line(f"VECTORS {k} double")
        w.floats(v, 3)
    return w.write(path)


def cell_corners(H_m, origin_m=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The 8 corners of origin + H·s in VTK_HEXAHEDRON order, shape (8,3)."""
    H = np.asarray(H_m, dtype=float)
    if H.shape != (3, 3):
        raise ValueError(f"H_m: shape must be (3, 3), found {H.shape}")
    o = np.asarray(origin_m, dtype=float).reshape(3)
    return o + _HEX_S @ H.T


def write_cell_vtk(path: str, H_m, origin_m=(0.0, 0.0, 0.0), binary: bool = False,
                   title: str = "DEM cell: origin + H*s, s in [0,1]^3 (H columns = cell vectors)") -> str:
    """Write the cell as one hexahedron in an unstructured grid. Returns the path."""
    pts = cell_corners(H_m, origin_m)
    w = _Writer(binary)
    _header(w, title, "UNSTRUCTURED_GRID")
    w.line("POINTS 8 double")
    w.floats(pts, 3)
    w.line("CELLS 1 9")
    w.ints(np.array([[8, 0, 1, 2, 3, 4, 5, 6, 7]]), 9)
    w.line("CELL_TYPES 1")
    w.ints(np.array([[VTK_HEXAHEDRON]]), 1)
    w.line("CELL_DATA 1")
    w.line("SCALARS volume_m3 double 1")
    w.line("LOOKUP_TABLE default")
    w.floats(np.array([abs(np.linalg.det(np.asarray(H_m, dtype=float)))]), 1)
    return w.write(path)


def export_specimen_vtk(spec, basename: str, binary: bool = False,
                        scalars: Optional[Dict[str, Sequence[float]]] = None) -> Tuple[str, str]:
    """Write `<basename>_spheres.vtk` and `<basename>_cell.vtk` for a studies.specimen.format.Specimen.

    Point data: radius, velocity, spin, particle id, density (if per particle) and `scalars`."""
    sc = {"id": np.arange(spec.n_particles, dtype=float)}
    if spec.density_kg_m3 is not None:
        sc["density"] = spec.density_kg_m3
    sc.update(scalars or {})
    p1 = write_spheres_vtk(basename + "_spheres.vtk", spec.positions_m, spec.radii_m, spec.velocities_m_per_s,
                           spec.spins_rad_per_s, scalars=sc, binary=binary,
                           title=f"DEM spheres, procedure {spec.provenance.get('procedure')} (SI units)")
    origin, M, _ = spec.effective_box()
    p2 = write_cell_vtk(basename + "_cell.vtk", M, origin, binary=binary)
    return p1, p2


# ------------------------------------------------------------------------------ reader

def read_legacy_vtk(path: str) -> dict:
    """Parse the subset of legacy VTK written by this module (ASCII or BINARY).

    Returns {'title', 'mode', 'dataset', 'points' (N,3), 'vertices' or 'cells',
    'cell_types', 'point_data': {name: array}, 'cell_data': {name: array}}."""
    with open(path, "rb") as fh:
        buf = fh.read()
    pos = 0

    def readline() -> str:
        nonlocal pos
        while True:
            end = buf.index(b"\n", pos)
            s = buf[pos:end].decode("ascii").strip()
            pos = end + 1
            if s:
                return s

    def read_numbers(count: int, kind: str, binary: bool) -> np.ndarray:
        nonlocal pos
        if binary:
            dt = {"double": ">f8", "float": ">f4", "int": ">i4"}[kind]
            nbytes = count * np.dtype(dt).itemsize
            a = np.frombuffer(buf[pos:pos + nbytes], dtype=dt)
            if a.size != count:
                raise ValueError(f"{path}: truncated binary block")
            pos += nbytes
            if pos < len(buf) and buf[pos:pos + 1] == b"\n":
                pos += 1
            return a.astype(float if kind != "int" else np.int64)
        vals: list = []
        while len(vals) < count:
            vals.extend(readline().split())
        if len(vals) != count:
            raise ValueError(f"{path}: expected {count} values, got {len(vals)}")
        return np.array(vals, dtype=float if kind != "int" else np.int64)

    if not readline().startswith("# vtk DataFile Version"):
        raise ValueError(f"{path}: not a legacy VTK file")
    out: dict = {"title": readline(), "point_data": {}, "cell_data": {}}
    mode = readline().upper()
    binary = mode == "BINARY"
    out["mode"] = mode
    out["dataset"] = readline().split()[1]
    section = None
    while pos < len(buf):
        try:
            tok = readline().split()
        except ValueError:
            break
        key = tok[0].upper()
        if key == "POINTS":
            n = int(tok[1])
            out["points"] = read_numbers(3 * n, tok[2], binary).reshape(n, 3)
        elif key == "VERTICES":
            out["vertices"] = read_numbers(int(tok[2]), "int", binary).reshape(int(tok[1]), -1)
        elif key == "CELLS":
            out["cells"] = read_numbers(int(tok[2]), "int", binary)
        elif key == "CELL_TYPES":
            out["cell_types"] = read_numbers(int(tok[1]), "int", binary)
        elif key == "POINT_DATA":
            section, count = "point_data", int(tok[1])
        elif key == "CELL_DATA":
            section, count = "cell_data", int(tok[1])
        elif key == "SCALARS":
            ncomp = int(tok[3]) if len(tok) > 3 else 1
            lt = readline().split()
            if lt[0].upper() != "LOOKUP_TABLE":
                raise ValueError(f"{path}: expected LOOKUP_TABLE after SCALARS {tok[1]}")
            a = read_numbers(count * ncomp, tok[2], binary)
            out[section][tok[1]] = a if ncomp == 1 else a.reshape(count, ncomp)
        elif key == "VECTORS":
            out[section][tok[1]] = read_numbers(3 * count, tok[2], binary).reshape(count, 3)
        else:
            raise ValueError(f"{path}: unsupported keyword {tok[0]!r}")
    return out
