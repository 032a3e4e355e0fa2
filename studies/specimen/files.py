"""A simulation to and from a specimen file: the dem-specimen file (studies.specimen.format) with
its exact engine-state sidecar FILE.engine_state.npz (engine_ext.state_io; its SHA-256 is
recorded in the specimen's provenance['engine_state'], so the pair is checked on load)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

import engine_ext as ee
from engine_ext import state_io

from studies.core.parameters import Campaign
from studies.specimen.format import (Specimen, SpecimenFileError, friction, load_specimen, make_provenance,
                                     canonical_material)
from studies.specimen.history import history_from_state, state_with_history
from studies.specimen.procedure import PROCEDURE

STATE_FORMAT = state_io.FORMAT
STATE_SUFFIX = ".engine_state.npz"


class EngineStateError(SpecimenFileError):
    """The engine-state sidecar is missing, corrupted or does not belong to its specimen."""


def state_path_for(specimen_path) -> Path:
    p = Path(specimen_path)
    stem = p.name[:-4] if p.name.endswith(".npz") else p.name
    return p.with_name(stem + STATE_SUFFIX)


def _material_dict(m) -> dict:
    return {k: float(getattr(m, k)) for k in ("density_kg_m3", "young_Pa", "restitution", "stiffness_ratio",
                                                "mu_static", "mu_dynamic", "mu_rolling", "damping_ratio_override")}


def _options_dict(o) -> dict:
    return {"rolling": bool(o.rolling), "twisting": bool(o.twisting), "energy": bool(o.energy),
            "gravity_m_per_s2": [float(g) for g in o.gravity_m_per_s2], "local_damping": float(o.local_damping),
            "skin_fraction": float(o.skin_fraction), "max_overlap_ratio": float(o.max_overlap_ratio),
            "threads": int(o.threads)}


def material_record(camp: Campaign, sim) -> dict:
    """The campaign's material record plus the engine's exact material and options (rebuild)."""
    return {**camp.material_record(),
            "engine": {"material": _material_dict(sim.material), "options": _options_dict(sim.options),
                       "steps_per_cycle_N": float(sim.timestep_record["steps_per_cycle_N"]),
                       "dt_s": float(sim.dt_s), "damping_ratio": float(sim.damping_ratio)}}


def specimen_walls(sim) -> list:
    """The walls of a simulation in the specimen format (axis-aligned planes: axis, sense, position):
    a cell face of an axis-aligned cell, or a plane whose normal is an axis. Others (tilted planes,
    cylinders) have no place in the format and are refused."""
    H = np.asarray(sim.cell_H_m)
    out = []
    for k, w in enumerate(sim.walls()):
        if w["shape"] == "cell_face":
            a = int(w["axis"])
            if np.abs(H[:, a] - H[a, a] * np.eye(3)[a]).max() > 1e-12 * abs(H[a, a]):
                raise ValueError(f"walls[{k}]: a cell face of a tilted cell is not an axis-aligned plane")
            sense, pos = (1, 0.0) if int(w["side"]) == 0 else (-1, float(H[a, a]))
        elif w["shape"] == "plane" and np.sort(np.abs(np.asarray(w["normal"])))[-2] == 0.0:
            a = int(np.argmax(np.abs(np.asarray(w["normal"]))))
            sense, pos = int(np.sign(w["normal"][a])), float(w["point_m"][a])
        else:
            raise ValueError(f"walls[{k}]: a {w['shape']} wall that is not axis-aligned has no place in a specimen file")
        out.append({"axis": a, "sense": sense, "position_m": pos, "velocity_m_per_s": tuple(w["velocity_m_per_s"]),
                    "young_Pa": float(w["young_Pa"]), "no_slip": bool(w["no_slip"]), "name": str(w["shape"])})
    return out


def engine_walls(spec: Specimen) -> list:
    """engine_ext walls of a specimen file: cell faces where the file says so (name 'cell_face'),
    planes otherwise."""
    walls = []
    for w in spec.walls:
        E = w["young_Pa"] or 1e9
        if w.get("name") == "cell_face":
            walls.append(ee.cell_face_wall(w["axis"], 0 if w["sense"] > 0 else 1, young_Pa=E, no_slip=w["no_slip"],
                                           no_roll=w["no_slip"]))
        else:
            n = np.zeros(3)
            n[w["axis"]] = w["sense"] or 1
            point = np.zeros(3)
            point[w["axis"]] = w["position_m"]
            walls.append(ee.plane_wall(point, n, young_Pa=E, no_slip=w["no_slip"], no_roll=w["no_slip"],
                                       velocity_m_per_s=w["velocity_m_per_s"]))
    return walls


def save_simulation(sim, path, camp: Campaign, procedure: str = PROCEDURE, parameters: Optional[dict] = None,
                    seed: Optional[int] = None, with_state: bool = True) -> Path:
    """Write sim to a dem-specimen file (+ the exact engine-state sidecar if with_state); its walls
    as axis-aligned planes (specimen_walls), its periodicity as it is."""
    path = Path(path)
    state = state_io.in_particle_order(sim.get_state())  # the file's particle order is the user's
    prov_extra = {}
    if with_state:
        sp = state_path_for(path)
        digest = state_io.save(sp, state, {"engine_version": f"engine_ext {ee.__version__}", "specimen_file": path.name})
        prov_extra["engine_state"] = {"file": sp.name, "sha256": digest, "format": STATE_FORMAT,
                                      "state_version": int(state["state_version"]),
                                      "restore": "studies.specimen.load_simulation(path): builds the Simulation "
                                                 "from material['engine'] and calls set_state (bitwise resume)"}
    spec = Specimen(positions_m=state["positions_m"], radii_m=np.asarray(sim.radii_m),
                    cell_H_m=state["cell_H_m"], velocities_m_per_s=state["velocities_m_per_s"],
                    spins_rad_per_s=state["spins_rad_per_s"], periodic=tuple(sim.periodic), walls=specimen_walls(sim),
                    cell_L_per_s=np.asarray(sim.velocity_gradient_per_s), stress_Pa=np.asarray(sim.stress_Pa()),
                    material=material_record(camp, sim), contacts=history_from_state(state),
                    provenance=make_provenance(procedure, parameters or {}, seed=seed,
                                               engine_version=f"engine_ext {ee.__version__}", **prov_extra))
    spec.save(str(path))
    return path


def exact_state(path, spec: Specimen) -> dict:
    """The verified engine state of the specimen file `path` (loaded as `spec`): its sidecar
    FILE.engine_state.npz, else the name recorded at save time; the SHA-256 recorded in the
    specimen decides whether it belongs to it. EngineStateError otherwise."""
    rec = (spec.provenance or {}).get("engine_state")
    if not rec:
        raise EngineStateError(f"{path}: no engine state recorded in this specimen (provenance['engine_state'])")
    cands = [state_path_for(path), Path(path).with_name(rec.get("file", ""))]
    sp = next((c for c in cands if c.is_file()), cands[0])
    try:
        state, meta, _ = state_io.load(sp)
    except state_io.StateFileError as exc:
        raise EngineStateError(str(exc)) from None
    if meta.get("sha256") != rec.get("sha256"):
        raise EngineStateError(f"{sp}: SHA-256 {meta.get('sha256')} differs from the one recorded in the specimen "
                               f"({rec.get('sha256')}): the sidecar belongs to another specimen")
    if state["positions_m"].shape != spec.positions_m.shape or \
            state["positions_m"].tobytes() != spec.positions_m.tobytes():
        raise EngineStateError(f"{path}: engine-state positions differ from the specimen's")
    return state


def engine_material_from(material: dict):
    """engine_ext material of a specimen file: the exact one recorded under material['engine'],
    else from the campaign names (either spelling, studies.specimen.format.canonical_material)."""
    m = dict((material.get("engine") or {}).get("material") or {})
    if m:
        return ee.material(**m)
    c = canonical_material(material)
    mu_s, mu_d = friction(c, default=0.5)
    return ee.material(density_kg_m3=float(c.get("density_kg_m3", 2650.0)), young_Pa=float(c.get("young_Pa", 1e8)),
                       restitution=float(c.get("restitution", 0.3)), stiffness_ratio=float(c.get("stiffness_ratio", 1.0)),
                       mu_static=mu_s, mu_dynamic=mu_d, mu_rolling=float(c.get("mu_rolling", 0.0)))


def load_simulation(path, threads: Optional[int] = None, exact: Optional[bool] = None):
    """Rebuild an engine_ext Simulation from a specimen file.

    exact=None: restore the exact engine state when the sidecar is recorded (verified), else
    rebuild from the specimen alone. exact=True: require the sidecar (EngineStateError if
    missing or corrupted). exact=False: ignore it and rebuild from the specimen file alone
    (studies.specimen.history.state_with_history: close, not bitwise). The specimen itself is
    verified by studies.specimen.format.load_specimen (SpecimenFileError on damage)."""
    spec = load_specimen(str(path))
    if spec.density_kg_m3 is not None and np.ptp(spec.density_kg_m3) > 0:
        raise ValueError(f"{path}: per-particle densities differ; engine_ext has one material")
    eng = spec.material.get("engine") or {}
    o = dict(eng.get("options") or {"rolling": True, "twisting": True, "local_damping": 0.0})
    if threads is not None:
        o["threads"] = int(threads)
    if "gravity_m_per_s2" in o:
        o["gravity_m_per_s2"] = tuple(o["gravity_m_per_s2"])
    sim = ee.simulation(spec.positions_m, spec.radii_m, spec.cell_H_m, material=engine_material_from(spec.material),
                        options=ee.options(**o), steps_per_cycle_N=float(eng.get("steps_per_cycle_N", 15.0)),
                        periodic=tuple(spec.periodic), walls=engine_walls(spec))
    if exact is None:
        exact = bool(spec.provenance.get("engine_state"))
    if exact:
        sim.set_state(exact_state(path, spec))
        return sim
    sim.set_state(state_with_history(sim, spec))
    if np.any(spec.cell_L_per_s != 0):
        sim.set_velocity_gradient(spec.cell_L_per_s)
    return sim
