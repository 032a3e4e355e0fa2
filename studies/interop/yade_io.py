"""Round trip between specimen files (studies.specimen.format) and YADE 2023.02a scenes.

specimen_to_yade(spec, O=None, ...) builds the scene: spheres with a FrictMat (or any
material you pass), the periodic cell (O.periodic, O.cell.hSize = H, O.cell.velGrad = L),
velocities and spins, per-particle mass where the specimen has per-particle density, and
for fully non-periodic specimens the walls as YADE `Wall` bodies. The scene then works
with YADE's viewer, exporters and O.save/O.load. Engines are NOT created.

specimen_from_yade(O=None, ...) reads a YADE scene back: spheres (positions, radii,
velocities, angVel, density from mass), the cell (hSize, velGrad), Wall bodies, the
contact history of real interactions (FrictPhys.shearForce, CohFrictPhys moments) and
the stress (utils.getStress, periodic scenes only). The cell's L is the pending request
O.cell.nextVelGrad when there is one (an assignment to O.cell.velGrad lands there and
becomes velGrad in NewtonIntegrator at the next step), else O.cell.velGrad.

Sign conventions
----------------
* YADE stresses are tension-positive. Specimen.stress_Pa is COMPRESSION-POSITIVE:
  stress_Pa = -utils.getStress().
* Contact forces: in Law2_ScGeom_FrictPhys_CundallStrack the force on body id1 is
  -(normalForce + shearForce), so phys.shearForce acts on id2. The specimen stores the
  tangential force on particle i: ft_N = -shearForce when i = id1. Likewise the rolling
  moment on i = id1 is -(moment_bending + moment_twist) for CohFrictPhys.
* Image shift: YADE's interaction.cellDist k places id2 at pos2 + hSize·k, the same as
  the specimen's `shift` (partner at x_j + H·k). A particle-wall contact has j = -(w+1).

Limitations (YADE 2023.02a)
---------------------------
* O.periodic is all-or-nothing. A periodic cell with Wall bodies aborts the process in
  InsertionSortCollider (assertion: body extent < 0.99 cell size). Mixed specimens
  (e.g. periodic x, y with walls on z) therefore raise ValueError unless
  mixed="periodic_without_walls", which makes all axes periodic and drops the walls.
* Contact history is read from YADE but not written into it: YADE rebuilds interactions
  with its collider, with zero shear history.
* Only Sphere and Wall bodies are read; others raise ValueError unless unsupported="skip".

Materials
---------
With material=None a FrictMat is made from spec.material:
  young <- young_Pa, poisson <- stiffness_ratio (YADE's Ip2_FrictMat_FrictMat_FrictPhys uses
  ks = kn·poisson, so `poisson` is the shear-to-normal stiffness ratio, see
  reference/yade_notes.md), frictionAngle <- atan(mu), density <- density_kg_m3 (a dict with
  the names of version-1 files is read through studies.specimen.format.canonical_material); missing keys fall back to
  DEFAULT_MATERIAL and the values used are returned. Pass a dict of FrictMat attributes or
  a YADE Material instance to override. Walls get a copy with young = the wall's young_Pa when given.

Importing YADE from /usr/bin/python3: import_yade() adds
/usr/lib/x86_64-linux-gnu/yade-double/py to sys.path (docs/CONVENTIONS.md); inside
`yade -n -x script.py` it is already importable.
"""
from __future__ import annotations

import importlib
import math
import os
import sys
from typing import Any, Dict, Optional

import numpy as np

from studies.specimen.format import ContactHistory, Specimen, canonical_material, friction, make_provenance

YADE_PY_PATH = "/usr/lib/x86_64-linux-gnu/yade-double/py"

DEFAULT_MATERIAL = {"young_Pa": 1.0e8, "stiffness_ratio": 1.0, "mu": 0.5, "density_kg_m3": 2650.0}


def import_yade():
    """Import and return the yade module (adding the Debian path when needed)."""
    try:
        return importlib.import_module("yade")
    except ImportError:
        if os.path.isdir(YADE_PY_PATH) and YADE_PY_PATH not in sys.path:
            sys.path.insert(0, YADE_PY_PATH)
        return importlib.import_module("yade")


def _omega(O):
    return O if O is not None else import_yade().O


def _vec(y, v) -> Any:
    return y.Vector3(float(v[0]), float(v[1]), float(v[2]))


def _mat3(y, m) -> Any:
    m = np.asarray(m, dtype=float)
    return y.Matrix3(*[float(m[i, j]) for i in range(3) for j in range(3)])


def _np3(v) -> np.ndarray:
    return np.array([float(v[0]), float(v[1]), float(v[2])])


def _np33(m) -> np.ndarray:
    return np.array([[float(m[i, j]) for j in range(3)] for i in range(3)])


def frictmat_parameters(material: Dict[str, Any]) -> Dict[str, float]:
    """FrictMat attributes from a specimen material dict (see module docstring)."""
    given = {k: v for k, v in canonical_material(material or {}).items() if v is not None}
    m = {**DEFAULT_MATERIAL, **given}
    return {"young": float(m["young_Pa"]), "poisson": float(m["stiffness_ratio"]),
            "frictionAngle": math.atan(friction(m)[0]), "density": float(m["density_kg_m3"])}


def specimen_to_yade(spec: Specimen, O=None, *, material=None, clear: bool = True,
                     mixed: str = "error") -> Dict[str, Any]:
    """Put `spec` into the YADE scene O (default: yade.O). Returns
    {'sphere_ids', 'wall_ids', 'material_id', 'material_used', 'periodic', 'dropped_walls'}.

    clear=True calls O.reset() first (bodies, interactions, materials, engines, cell).
    Sphere k of the specimen becomes body id sphere_ids[k] (= k on a cleared scene)."""
    y = import_yade()
    from yade import utils  # noqa: WPS433 (needs yade on the path)
    O = _omega(O)
    spec.validate()
    if mixed not in ("error", "periodic_without_walls"):
        raise ValueError(f"mixed: must be 'error' or 'periodic_without_walls', found {mixed!r}")
    per = spec.periodic
    dropped = []
    if any(per) and not all(per):
        if mixed == "error":
            raise ValueError(f"periodic={per}: YADE 2023.02a has one periodic flag for all axes and aborts with "
                             "Wall bodies in a periodic cell; pass mixed='periodic_without_walls' to make every axis "
                             "periodic and drop the walls")
        dropped = list(spec.walls)
    periodic = any(per)
    if clear:
        O.reset()
    if isinstance(material, dict):
        mat = y.FrictMat(**material)
        used = dict(material)
    elif material is None:
        used = frictmat_parameters(spec.material)
        mat = y.FrictMat(**used)
    else:
        mat = material
        used = {"instance": type(material).__name__}
    mat.label = mat.label or "specimen_material"
    mat_id = O.materials.append(mat)
    if periodic:
        O.periodic = True
        O.cell.hSize = _mat3(y, spec.cell_H_m)
        O.cell.velGrad = _mat3(y, spec.cell_L_per_s)
        if np.any(spec.cell_origin_m != 0):
            raise ValueError(f"cell_origin_m: YADE periodic cells start at the origin, found {spec.cell_origin_m}; "
                             "shift the positions first")
    else:
        O.periodic = False
    bodies = []
    for k in range(spec.n_particles):
        b = utils.sphere(_vec(y, spec.positions_m[k]), float(spec.radii_m[k]), material=mat)
        b.state.vel = _vec(y, spec.velocities_m_per_s[k])
        b.state.angVel = _vec(y, spec.spins_rad_per_s[k])
        if spec.density_kg_m3 is not None:
            r = float(spec.radii_m[k])
            m = float(spec.density_kg_m3[k]) * 4.0 / 3.0 * math.pi * r ** 3
            b.state.mass = m
            inertia = 0.4 * m * r * r
            b.state.inertia = y.Vector3(inertia, inertia, inertia)
        bodies.append(b)
    sphere_ids = list(O.bodies.append(bodies))
    wall_ids = []
    if not periodic:
        for w in spec.walls:
            wm = mat
            if w["young_Pa"] > 0 and w["young_Pa"] != getattr(mat, "young", None):
                wm = y.FrictMat(young=w["young_Pa"], poisson=getattr(mat, "poisson", 1.0),
                                frictionAngle=getattr(mat, "frictionAngle", 0.0),
                                density=getattr(mat, "density", 1000.0), label=f"wall_{len(wall_ids)}")
                O.materials.append(wm)
            wb = utils.wall(float(w["position_m"]), axis=int(w["axis"]), sense=int(w["sense"]), material=wm)
            wb.state.vel = _vec(y, w["velocity_m_per_s"])
            wall_ids.append(O.bodies.append(wb))
    return {"sphere_ids": sphere_ids, "wall_ids": wall_ids, "material_id": mat_id, "material_used": used,
            "periodic": periodic, "dropped_walls": dropped}


def specimen_from_yade(O=None, *, material: Optional[Dict[str, Any]] = None, include_contacts: bool = True,
                       procedure: str = "yade-scene-export", parameters: Optional[dict] = None,
                       seed: Optional[int] = None, unsupported: str = "error",
                       density_rtol: float = 1e-12) -> Specimen:
    """Read the YADE scene O (default yade.O) into a Specimen (spheres and Wall bodies).

    material: extra entries merged over those read from the first sphere's material
    (young_Pa = young, stiffness_ratio = poisson, mu = tan(frictionAngle), density_kg_m3).
    Per-particle density is stored only when some sphere's mass differs from
    material density × sphere volume by more than density_rtol."""
    y = import_yade()
    from yade import utils
    O = _omega(O)
    if unsupported not in ("error", "skip"):
        raise ValueError(f"unsupported: must be 'error' or 'skip', found {unsupported!r}")
    spheres, walls, other = [], [], []
    for b in O.bodies:
        if b is None:
            continue
        if isinstance(b.shape, y.Sphere) and not b.isClump:
            spheres.append(b)
        elif isinstance(b.shape, y.Wall):
            walls.append(b)
        else:
            other.append(b)
    if other and unsupported == "error":
        kinds = sorted({type(b.shape).__name__ if b.shape is not None else "clump/None" for b in other})
        raise ValueError(f"scene holds {len(other)} bodies that are neither Sphere nor Wall ({kinds}); "
                         "pass unsupported='skip' to ignore them")
    if not spheres:
        raise ValueError("scene holds no spheres")
    index = {b.id: k for k, b in enumerate(spheres)}
    windex = {b.id: k for k, b in enumerate(walls)}
    pos = np.array([_np3(b.state.pos) for b in spheres])
    rad = np.array([float(b.shape.radius) for b in spheres])
    vel = np.array([_np3(b.state.vel) for b in spheres])
    spin = np.array([_np3(b.state.angVel) for b in spheres])
    mass = np.array([float(b.state.mass) for b in spheres])
    rho = mass / (4.0 / 3.0 * math.pi * rad ** 3)
    mat0 = spheres[0].material
    mat_dict: Dict[str, Any] = {"yade_material_class": type(mat0).__name__}
    for attr, key in (("young", "young_Pa"), ("poisson", "stiffness_ratio"), ("density", "density_kg_m3")):
        if hasattr(mat0, attr):
            mat_dict[key] = float(getattr(mat0, attr))
    if hasattr(mat0, "frictionAngle"):
        mat_dict["mu"] = math.tan(float(mat0.frictionAngle))
    mat_dict.update(canonical_material(material or {}))
    ref_rho = mat_dict.get("density_kg_m3")
    same_mat = all(b.material is mat0 or b.material.id == mat0.id for b in spheres)
    if ref_rho and same_mat and np.all(np.abs(rho - ref_rho) <= density_rtol * ref_rho):
        density = None
    else:
        density = rho
    if O.periodic:
        periodic = (True, True, True)
        H = _np33(O.cell.hSize)
        # Assigning O.cell.velGrad stores a request (nextVelGrad, velGradChanged); NewtonIntegrator
        # applies it at the next step and zeroes nextVelGrad. The gradient the scene continues
        # with is the pending request if there is one, else velGrad.
        pending = False
        if hasattr(O.cell, "nextVelGrad"):
            pending = bool(getattr(O.cell, "velGradChanged", False)) or bool(np.any(_np33(O.cell.nextVelGrad) != 0))
        L = _np33(O.cell.nextVelGrad) if pending else _np33(O.cell.velGrad)
        origin = np.zeros(3)
    else:
        periodic = (False, False, False)
        L = np.zeros((3, 3))
        lo = (pos - rad[:, None]).min(axis=0)
        hi = (pos + rad[:, None]).max(axis=0)
        for w in walls:
            a = int(w.shape.axis)
            x = float(w.state.pos[a])
            lo[a], hi[a] = min(lo[a], x), max(hi[a], x)
        H = np.diag(hi - lo)
        origin = lo
    wall_list = []
    for w in walls:
        a = int(w.shape.axis)
        wall_list.append({"axis": a, "sense": int(w.shape.sense), "position_m": float(w.state.pos[a]),
                          "velocity_m_per_s": tuple(_np3(w.state.vel)),
                          "young_Pa": float(getattr(w.material, "young", 0.0)), "no_slip": False,
                          "name": w.material.label if w.material.label else ""})
    contacts = None
    phys_kinds = set()
    if include_contacts:
        ci, cj, cs, cf, cm = [], [], [], [], []
        for it in O.interactions:
            if not it.isReal:
                continue
            id1, id2 = it.id1, it.id2
            phys = it.phys
            phys_kinds.add(type(phys).__name__)
            fs = _np3(phys.shearForce) if hasattr(phys, "shearForce") else np.zeros(3)
            mom = np.zeros(3)
            if hasattr(phys, "moment_twist") and hasattr(phys, "moment_bending"):
                mom = _np3(phys.moment_twist) + _np3(phys.moment_bending)
            k = np.array([int(it.cellDist[0]), int(it.cellDist[1]), int(it.cellDist[2])])
            if id1 in index and id2 in index:
                ci.append(index[id1]); cj.append(index[id2]); cs.append(k); cf.append(-fs); cm.append(-mom)
            elif id1 in windex and id2 in index:   # force on id2 (the sphere) is +shearForce
                ci.append(index[id2]); cj.append(-(windex[id1] + 1)); cs.append(np.zeros(3, int))
                cf.append(fs); cm.append(mom)
            elif id2 in windex and id1 in index:
                ci.append(index[id1]); cj.append(-(windex[id2] + 1)); cs.append(np.zeros(3, int))
                cf.append(-fs); cm.append(-mom)
            # interactions with skipped bodies are dropped
        c = len(ci)
        contacts = ContactHistory(i=np.array(ci, dtype=np.int64), j=np.array(cj, dtype=np.int64),
                                  shift=np.array(cs, dtype=np.int64).reshape(c, 3),
                                  ft_N=np.array(cf, dtype=float).reshape(c, 3),
                                  mr_Nm=np.array(cm, dtype=float).reshape(c, 3), flags=np.zeros(c, dtype=np.int64))
    stress = None
    if O.periodic:
        stress = -_np33(utils.getStress())  # YADE tension-positive -> compression-positive
    params = {"yade_iter": int(O.iter), "yade_time_s": float(O.time), "yade_dt_s": float(O.dt),
              "yade_engines": [type(e).__name__ for e in O.engines], "yade_phys_classes": sorted(phys_kinds),
              "contact_flags": "not available from YADE laws; all 0"}
    params.update(parameters or {})
    version = getattr(getattr(y, "config", None), "version", "unknown")
    prov = make_provenance(procedure, params, seed=seed, engine_version=f"YADE {version}")
    return Specimen(positions_m=pos, radii_m=rad, cell_H_m=H, velocities_m_per_s=vel, spins_rad_per_s=spin,
                    density_kg_m3=density, periodic=periodic, cell_origin_m=origin, cell_L_per_s=L,
                    stress_Pa=stress, walls=wall_list, material=mat_dict, contacts=contacts, provenance=prov)
