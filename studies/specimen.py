"""K0-consolidated periodic specimens at a target void ratio, as a tested step that writes a file.

Command line (compression-positive stresses, SI units in files, kPa in reports)::

    python3 -m studies.specimen --campaign 1 --e 0.79 --n 2000 --out FILE.npz [--report R.json]
                                [--seed S] [--threads T] [--poly] [--quiet]
    python3 -m studies.specimen family --campaign 1 --e 0.79 --out DIR [--sizes 1000,2000,...]
    python3 -m studies.specimen report FILE.npz [--out R.json]      # report of a saved specimen
    python3 -m studies.specimen yade FILE.npz OUT.yade.gz          # YADE scene, O.save, read back, compare
    python3 -m studies.specimen vtk FILE.npz BASE [--binary]        # ParaView files BASE_spheres.vtk, BASE_cell.vtk
    python3 -m studies.specimen quick --campaign 1 --e 0.79         # cached ~2000-particle specimen

`--n 16672 --e 0.79` (campaign 1) gives the thesis-size specimen.

Procedure (procedure version PROCEDURE_VERSION; every number below is in Procedure)
------------------------------------------------------------------------------------
1. Cloud: random sequential addition (studies.prepare.random_cloud) of n spheres in a
   cubic periodic cell at solid fraction 0.30, seeded. Monodisperse d, or (--poly) the
   campaign-3 Toyoura grading (studies.grading.toyoura_campaign3, D50 by mass = 1.8 mm,
   stratified sampling by number from the same seed).
2. Gas compression: a prescribed isotropic affine compression, frictionless, Cundall local
   damping 0.2, at a strain rate with inertial number I = 3e-3 at the target stress, up to
   solid fraction 0.50 (below any jamming; only a few contacts form). This state, "the
   cloud", is cached and shared by every trial of the search.
3. K0 compaction with the *compaction friction*: lateral strains held at zero
   (eps_x = eps_y = 0, L = diag(0, 0, Ldot)), a stress servo on the campaign's measure
   (p' for campaigns 1 and 2; sigma'_z for campaign 3) up to the target, max strain rate
   at I = 1e-3, until the stress is within 0.5 % and the unbalanced-force ratio < 0.05.
4. The study friction (mu, mu_r of the campaign) is restored and the K0 servo holds the
   target until the stress is within 0.2 % and the unbalanced-force ratio < 1e-3 for 100
   consecutive checks (5000 steps), max strain rate at I = 1e-4. Then the cell is
   stopped (L = 0) and local damping is switched off. The specimen is that state.

Target void ratio: the compaction-friction knob
------------------------------------------------
The thesis reached e = 0.79 and 0.75 by changing mu_r during compaction and then resetting
mu_r = 0.35. Here one monotone knob k in [0, 2] sets the friction during step 3:
  k <= 1: mu_c = k * mu (sliding), mu_r,c = 0         (frictionless ... mu, no rolling resistance)
  k >  1: mu_c = mu,  mu_r,c = (k - 1)^2 * MU_R_MAX    (the thesis's method: change mu_r only)
so for the thesis densities (which need k > 1) this IS the thesis's procedure; the first
branch extends it to denser targets. Larger k -> looser packing. The square makes e(k)
roughly linear (measured: e rises about as sqrt(mu_r,c) until it saturates near mu_r,c ~ 0.4). The knob is found by a
safeguarded secant / regula-falsi search on the end-of-consolidation e (all trials start
from the same cached cloud), to |e - e_target| <= 0.005. The first guess comes from the
trials already made (any n, any seed, same campaign) or from the measured table
PRIOR_KNOB_E. Unreachable targets are refused (TargetUnreachable) with the range measured
at k = 0 (frictionless jamming limit, e ~ 0.56 for monodisperse spheres) and k = 2.

Cache: every trial is logged in results/specimens/trials/<key>.json (small; commit it) and its
engine state kept in results/tmp/specimen_trials/<key>/ (git-ignored), so re-running a
command repeats no simulation. <key> hashes the campaign, procedure, n, seed, grading and
the engine binary (engine_fingerprint(): a rebuilt engine_ext gives other trajectories, so
its trials are new; older logs still serve as first guesses).

Files
-----
FILE.npz is a "dem-specimen" file (studies.specimen_io; docs/specimen_format.md): particles,
cell, stress (compression-positive), material (with the engine's exact material and options
under material["engine"]), contact history (the force-carrying pairs: i, j, image shift,
stored tangential force and rolling moment on i, sliding / rolling-limit flags) and
provenance (procedure, parameters, seed, engine version, git commit).
FILE.engine_state.npz (sidecar) holds engine_ext's exact checkpoint (Simulation.get_state():
pair list with the whole contact history, Verlet build positions, timestep history,
accumulators). Its SHA-256 is recorded in the specimen's provenance["engine_state"], so the
pair is checked on load. load_simulation(FILE) rebuilds a Simulation and, when the sidecar is
present and verified, restores it exactly (a resumed run is bitwise equal to the
uninterrupted one); without the sidecar it rebuilds from the specimen file alone (positions,
velocities, spins and contact history matched by (i, j, shift)), which is close but not
bitwise.
Velocities in the files are the fluctuating velocities; specimens are saved with L = 0, where
those equal the total velocities.

Boundaries: campaign 1 is a periodic cell, as in this project. Campaigns 2 and 3 used rigid
walls top and bottom and gravity pouring in the thesis; this module makes the fully periodic
version (no walls, no gravity), K0-consolidated the same way.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from engine_ext.atomic_io import atomic_savez, atomic_write_text

from studies import REPO_ROOT as ROOT
from studies.specimen_io import (ContactHistory, Specimen, SpecimenFileError, FLAG_ROLLING_LIMIT,
                                 FLAG_SLIDING, load_specimen, make_provenance, read_meta)

RESULTS_DIR = ROOT / "results" / "specimens"
# STUDIES_SPECIMEN_CACHE=DIR moves the trial cache (DIR/trials, DIR/states), e.g. for tests.
_CACHE_ENV = os.environ.get("STUDIES_SPECIMEN_CACHE")
TRIAL_LOG_DIR = Path(_CACHE_ENV) / "trials" if _CACHE_ENV else RESULTS_DIR / "trials"
TRIAL_STATE_DIR = Path(_CACHE_ENV) / "states" if _CACHE_ENV else ROOT / "results" / "tmp" / "specimen_trials"

PROCEDURE = "studies.specimen.k0_compaction_friction_search"
PROCEDURE_VERSION = 1
STATE_FORMAT = "engine_ext-state"
STATE_SUFFIX = ".engine_state.npz"

KNOB_MAX = 2.0
MU_R_MAX = 1.0  # rolling friction during compaction at k = KNOB_MAX


def _ee():
    """engine_ext, imported lazily (the YADE and VTK commands must run without it)."""
    import engine_ext as ee
    return ee


# ------------------------------------------------------------------------------------------ campaigns

@dataclasses.dataclass(frozen=True)
class Campaign:
    campaign: int
    poly: bool
    diameter_m: float          # monodisperse diameter; for --poly the D50 by mass
    density_kg_m3: float
    young_Pa: float
    poisson_nu: float          # thesis value; not used by the law (r_k sets k_t)
    mu: float
    restitution: float
    r_k: float
    mu_rolling: float
    wall_E_Pa: float           # thesis walls (not present in the periodic specimens)
    target_Pa: float
    on_mean_stress: bool       # True: servo on p'; False: on sigma'_z
    boundary: str

    @property
    def target_label(self) -> str:
        return ("p'" if self.on_mean_stress else "sigma'_z") + f" = {self.target_Pa / 1e3:g} kPa"


PERIODIC_NOTE_C1 = "periodic cell (RVE, no walls), as this project uses for campaign 1; the thesis used six frictionless walls"
PERIODIC_NOTE_C23 = ("fully periodic cell (no walls, no gravity): the thesis used rigid walls top and bottom and "
                     "gravity pouring; this is the periodic version, K0-consolidated the same way as campaign 1")


def campaign(c: int, poly: bool = False) -> Campaign:
    """The thesis parameters of campaign c (campaigns.md); poly selects the campaign-3 grading."""
    if c == 1:
        if poly:
            raise ValueError("poly: campaign 1 is monodisperse (d = 0.4 mm); --poly applies to campaigns 2 and 3")
        return Campaign(1, False, 0.4e-3, 2667.0, 1.0e8, 0.3, 0.5, 0.3, 1.0, 0.35, 1.0e9, 100e3, True,
                        PERIODIC_NOTE_C1)
    if c == 2:
        return Campaign(2, poly, 1.8e-3, 2650.0, 1.0e9, 0.3, 0.5, 0.3, 1.0, 0.3, 1.0e11, 100e3, True,
                        PERIODIC_NOTE_C23)
    if c == 3:
        # thesis sigma'_v0: 151.3 kPa monodisperse, 170.2 kPa polydisperse
        return Campaign(3, poly, 1.8e-3, 2650.0, 1.0e9, 0.3, 0.5, 0.3, 1.0, 0.3, 1.0e11,
                        170.2e3 if poly else 151.3e3, False, PERIODIC_NOTE_C23)
    raise ValueError(f"campaign: must be 1, 2 or 3, found {c!r}")


THESIS = {
    1: {"by_e": {0.79: {"e": 0.79, "K0": 0.54, "n_particles": 16672, "p_kPa": 100.0},
                 0.75: {"e": 0.75, "K0": 0.60, "n_particles": 17053, "p_kPa": 100.0}},
        "note": "thesis ch. 4: 10x10x10 mm, K0-consolidated at p' = 100 kPa, six frictionless walls"},
    2: {"by_e": {}, "p_kPa": 100.0,
        "note": "thesis ch. 5: walls top/bottom, poured under gravity, K0 to p' = 100 kPa; e not given in campaigns.md"},
    3: {"by_e": {}, "sigma_v0_kPa": {"mono": 151.3, "poly": 170.2}, "Zm": {"mono": 4.3, "poly": 4.1},
        "note": "thesis ch. 6: sigma'_v0 and initial Zm as reported"},
}


def thesis_reference(c: int, e_target: Optional[float], poly: bool = False) -> dict:
    t = THESIS[c]
    out: Dict[str, Any] = {"note": t["note"]}
    if e_target is not None:
        for e_ref, vals in t["by_e"].items():
            if abs(e_ref - e_target) < 1e-9:
                out.update(vals)
    if c == 3:
        kind = "poly" if poly else "mono"
        out["sigma_v0_kPa"] = t["sigma_v0_kPa"][kind]
        out["Zm"] = t["Zm"][kind]
    if c == 2:
        out["p_kPa"] = t["p_kPa"]
    return out


# ------------------------------------------------------------------------------------------ procedure

@dataclasses.dataclass(frozen=True)
class Procedure:
    cloud_solid_fraction: float = 0.30
    gas_solid_fraction: float = 0.50
    gas_inertial_number: float = 3e-3
    compaction_inertial_number: float = 1e-3
    hold_inertial_number: float = 1e-4
    local_damping: float = 0.2
    compaction_stress_tolerance: float = 5e-3
    compaction_unbalanced_tolerance: float = 0.05
    compaction_hold_checks: int = 20
    hold_stress_tolerance: float = 2e-3
    hold_unbalanced_tolerance: float = 1e-3
    hold_checks: int = 100
    max_compaction_steps: int = 3_000_000
    max_hold_steps: int = 1_000_000
    steps_per_cycle_N: float = 15.0
    size_method: str = "stratified"   # grading sampling (--poly)

    def rate_for(self, inertial_number: float, camp: Campaign) -> float:
        """Strain rate (1/s) giving inertial number I = rate * d * sqrt(rho / target) (Eq. 3.32)."""
        return inertial_number / (camp.diameter_m * math.sqrt(camp.density_kg_m3 / camp.target_Pa))


DEFAULT_PROCEDURE = Procedure()


def compaction_friction(knob: float, camp: Campaign) -> Tuple[float, float]:
    """(mu_c, mu_r,c) used during K0 compaction for knob k in [0, KNOB_MAX] (module docstring)."""
    if not (0.0 <= knob <= KNOB_MAX):
        raise ValueError(f"knob: must be in [0, {KNOB_MAX}], found {knob}")
    if knob <= 1.0:
        return knob * camp.mu, 0.0
    return camp.mu, (knob - 1.0) ** 2 * MU_R_MAX


# Measured (knob, e at the end of K0 consolidation), campaign 1, n = 300, seed 0, this procedure.
# Only a first guess for the search and the basis of the quick refusal; real trials replace it.
PRIOR_KNOB_E = {
    (1, False): [(0.0, 0.566), (0.5, 0.686), (1.0, 0.725), (1.387, 0.788), (1.592, 0.811), (2.0, 0.817)],
}
REFUSE_MARGIN = 0.02   # a target this far outside the prior range is refused without a run


def specimen_radii(camp: Campaign, n: int, seed: int, proc: Procedure = DEFAULT_PROCEDURE) -> np.ndarray:
    if camp.poly:
        from studies.grading import sample_diameters, toyoura_campaign3
        table, _ = toyoura_campaign3(target_mean_m=camp.diameter_m, definition="d50_mass")
        return 0.5 * sample_diameters(table, n, seed, method=proc.size_method)
    return np.full(n, 0.5 * camp.diameter_m)


def engine_material(camp: Campaign, mu: Optional[float] = None, mu_rolling: Optional[float] = None):
    ee = _ee()
    m = camp.mu if mu is None else mu
    return ee.material(density_kg_m3=camp.density_kg_m3, young_Pa=camp.young_Pa, restitution=camp.restitution,
                       stiffness_ratio=camp.r_k, mu_static=m, mu_dynamic=m,
                       mu_rolling=camp.mu_rolling if mu_rolling is None else mu_rolling)


def engine_options(local_damping: float, threads: int = 1):
    return _ee().options(rolling=True, twisting=True, local_damping=local_damping, threads=int(threads))


def _material_dict(m) -> dict:
    return {k: float(getattr(m, k)) for k in ("density_kg_m3", "young_Pa", "restitution", "stiffness_ratio",
                                                "mu_static", "mu_dynamic", "mu_rolling", "damping_ratio_override")}


def _options_dict(o) -> dict:
    return {"rolling": bool(o.rolling), "twisting": bool(o.twisting), "energy": bool(o.energy),
            "gravity_m_per_s2": [float(g) for g in o.gravity_m_per_s2], "local_damping": float(o.local_damping),
            "skin_fraction": float(o.skin_fraction), "max_overlap_ratio": float(o.max_overlap_ratio),
            "threads": int(o.threads)}


def void_ratio(sim) -> float:
    r = np.asarray(sim.radii_m)
    return float(sim.volume_m3 / np.sum(4.0 / 3.0 * np.pi * r ** 3) - 1.0)


# ------------------------------------------------------------------------------------------ engine state files

class EngineStateError(SpecimenFileError):
    """The engine-state sidecar is missing, corrupted or does not belong to its specimen."""


def _state_arrays(state: dict) -> Tuple[Dict[str, np.ndarray], Dict[str, str]]:
    arrays, kinds = {}, {}
    for k, v in state.items():
        if isinstance(v, bool):
            arrays[k], kinds[k] = np.array(v), "bool"
        elif isinstance(v, int):
            arrays[k], kinds[k] = np.array(v, dtype=np.int64), "int"
        elif isinstance(v, float):
            arrays[k], kinds[k] = np.array(v, dtype=np.float64), "float"
        elif isinstance(v, (list, tuple)):
            arrays[k], kinds[k] = np.array(v, dtype=np.float64), "list"
        else:
            arrays[k], kinds[k] = np.ascontiguousarray(np.asarray(v)), "array"
    return arrays, kinds


def _state_from_arrays(arrays: Dict[str, np.ndarray], kinds: Dict[str, str]) -> dict:
    out = {}
    for k, kind in kinds.items():
        a = arrays[k]
        out[k] = {"bool": lambda x: bool(x), "int": lambda x: int(x), "float": lambda x: float(x),
                  "list": lambda x: [float(v) for v in x.tolist()], "array": lambda x: x}[kind](a)
    return out


def _arrays_sha256(arrays: Dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode() + b"\0" + a.dtype.str.encode() + b"\0" + repr(tuple(a.shape)).encode() + b"\0")
        h.update(a.tobytes())
    return h.hexdigest()


def _atomic_savez(path: Path, arrays: Dict[str, np.ndarray]) -> None:
    atomic_savez(path, arrays, compressed=True)


def write_state_file(path, state: dict, extra_meta: Optional[dict] = None) -> str:
    """Write Simulation.get_state() to an .npz (arrays + JSON __meta__ with the SHA-256); returns the digest."""
    arrays, kinds = _state_arrays(state)
    digest = _arrays_sha256(arrays)
    meta = {"format": STATE_FORMAT, "state_version": int(state.get("state_version", 0)), "kinds": kinds,
            "sha256": digest, **(extra_meta or {})}
    _atomic_savez(Path(path), {**arrays, "__meta__": np.array(json.dumps(meta, sort_keys=True))})
    return digest


def read_state_file(path, expect_sha256: Optional[str] = None) -> Tuple[dict, dict]:
    """(state, meta) from write_state_file's output, verified; EngineStateError otherwise."""
    path = Path(path)
    if not path.is_file():
        raise EngineStateError(f"{path}: engine-state file not found")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # zipfile / zlib / numpy format errors
        raise EngineStateError(f"{path}: not a readable engine-state archive ({type(exc).__name__}: {exc})") from None
    try:
        meta = json.loads(str(arrays.pop("__meta__")))
    except Exception as exc:
        raise EngineStateError(f"{path}: missing or unreadable __meta__ header ({exc})") from None
    if meta.get("format") != STATE_FORMAT:
        raise EngineStateError(f"{path}: format {meta.get('format')!r}, expected {STATE_FORMAT!r}")
    kinds = meta.get("kinds") or {}
    if set(kinds) != set(arrays):
        raise EngineStateError(f"{path}: arrays {sorted(set(arrays) ^ set(kinds))} do not match the header")
    digest = _arrays_sha256(arrays)
    if digest != meta.get("sha256"):
        raise EngineStateError(f"{path}: checksum mismatch (stored {meta.get('sha256')}, computed {digest}): corrupted")
    if expect_sha256 is not None and digest != expect_sha256:
        raise EngineStateError(f"{path}: SHA-256 {digest} differs from the one recorded in the specimen "
                               f"({expect_sha256}): the sidecar belongs to another specimen")
    return _state_from_arrays(arrays, kinds), meta


def state_path_for(specimen_path) -> Path:
    p = Path(specimen_path)
    stem = p.name[:-4] if p.name.endswith(".npz") else p.name
    return p.with_name(stem + STATE_SUFFIX)


# ------------------------------------------------------------------------------------------ cloud and trials

_FINGERPRINT: Dict[str, str] = {}


def engine_fingerprint() -> str:
    """SHA-256 (first 16 hex) of the engine_ext binary: trials are only reused with the same build,
    since any change of the force loop changes the trajectories."""
    if "v" not in _FINGERPRINT:
        ee = _ee()
        h = hashlib.sha256()
        with open(ee._core.__file__, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        _FINGERPRINT["v"] = f"engine_ext {ee.__version__} build {h.hexdigest()[:16]}"
    return _FINGERPRINT["v"]


def cache_key(camp: Campaign, n: int, seed: int, proc: Procedure = DEFAULT_PROCEDURE) -> str:
    blob = json.dumps({"procedure": PROCEDURE, "version": PROCEDURE_VERSION, "campaign": dataclasses.asdict(camp),
                       "proc": dataclasses.asdict(proc), "n": int(n), "seed": int(seed),
                       "knob": [KNOB_MAX, MU_R_MAX], "engine": engine_fingerprint()}, sort_keys=True)
    tag = f"c{camp.campaign}{'p' if camp.poly else 'm'}_n{n}_s{seed}"
    return tag + "_" + hashlib.sha256(blob.encode()).hexdigest()[:12]


def _log(quiet: bool, msg: str) -> None:
    if not quiet:
        print(msg, flush=True)


def make_cloud(camp: Campaign, n: int, seed: int, proc: Procedure = DEFAULT_PROCEDURE, threads: int = 1,
               quiet: bool = True, cache: bool = True) -> dict:
    """Steps 1-2: the seeded cloud compressed (gas phase) to proc.gas_solid_fraction.
    Returns {x, r, H (of the raw cloud), state (engine state after the gas phase)}; cached."""
    from studies.prepare import random_cloud
    key = cache_key(camp, n, seed, proc)
    path = TRIAL_STATE_DIR / key / "cloud.npz"
    if cache and path.is_file():
        try:
            state, meta = read_state_file(path)
            with np.load(path.with_name("cloud_build.npz"), allow_pickle=False) as z:
                return {"x": z["x"], "r": z["r"], "H": z["H"], "state": state, "cached": True}
        except (SpecimenFileError, OSError, KeyError, ValueError):
            pass
    ee = _ee()
    t0 = time.perf_counter()
    x, r, H = random_cloud(n, specimen_radii(camp, n, seed, proc), solid_fraction=proc.cloud_solid_fraction, seed=seed)
    sim = ee.simulation(x, r, H, material=engine_material(camp, 0.0, 0.0),
                        options=engine_options(proc.local_damping, threads), steps_per_cycle_N=proc.steps_per_cycle_N)
    phi0 = 1.0 / (1.0 + void_ratio(sim))
    rate = proc.rate_for(proc.gas_inertial_number, camp)
    steps = int(math.ceil(math.log(proc.gas_solid_fraction / phi0) / (3.0 * rate * sim.dt_s)))
    sim.set_velocity_gradient(-rate * np.eye(3))
    sim.run(steps)
    sim.set_velocity_gradient(np.zeros((3, 3)))
    state = sim.get_state()
    _log(quiet, f"[cloud] n = {n}, seed {seed}: compressed to solid fraction {1 / (1 + void_ratio(sim)):.3f} "
                f"in {steps} steps at {rate:.3g} 1/s, {sim.contact_stats()['n_contacts']} contacts, "
                f"{time.perf_counter() - t0:.1f} s")
    if cache:
        _atomic_savez(path.with_name("cloud_build.npz"), {"x": x, "r": r, "H": H})
        write_state_file(path, state, {"what": "cloud after gas compression", "key": key})
    return {"x": x, "r": r, "H": H, "state": state, "cached": False}


def _sim_from_state(camp: Campaign, cloud: dict, state: dict, material, options, proc: Procedure):
    ee = _ee()
    sim = ee.simulation(cloud["x"], cloud["r"], cloud["H"], material=material, options=options,
                        steps_per_cycle_N=proc.steps_per_cycle_N)
    sim.set_state(state)
    return sim


def stress_summary(sim) -> dict:
    s = np.asarray(sim.stress_Pa())
    return {"p_Pa": float(np.trace(s) / 3.0), "sigma_z_Pa": float(s[2, 2]),
            "K0": float((s[0, 0] + s[1, 1]) / (2.0 * s[2, 2])) if s[2, 2] != 0 else float("nan")}


def run_trial(camp: Campaign, cloud: dict, knob: float, proc: Procedure = DEFAULT_PROCEDURE, threads: int = 1,
              quiet: bool = True):
    """Steps 3-4 from the cloud at compaction-friction knob k; returns (sim, record)."""
    from studies.prepare import consolidate
    mu_c, mu_r_c = compaction_friction(knob, camp)
    t0 = time.perf_counter()
    sim = _sim_from_state(camp, cloud, cloud["state"], engine_material(camp, mu_c, mu_r_c),
                          engine_options(proc.local_damping, threads), proc)
    info_c, info_h = {}, {}
    ok_c = consolidate(sim, camp.target_Pa, axes=(False, False, True), on_mean_stress=camp.on_mean_stress,
                       max_strain_rate_per_s=proc.rate_for(proc.compaction_inertial_number, camp),
                       max_steps=proc.max_compaction_steps, report_every=20_000, label=f"compaction k={knob:.4f}",
                       quiet=quiet, unbalanced_tolerance=proc.compaction_unbalanced_tolerance,
                       stress_tolerance=proc.compaction_stress_tolerance, hold_steps=proc.compaction_hold_checks,
                       info=info_c)
    e_c = void_ratio(sim)
    sim.material = engine_material(camp)  # study friction restored
    ok_h = consolidate(sim, camp.target_Pa, axes=(False, False, True), on_mean_stress=camp.on_mean_stress,
                       max_strain_rate_per_s=proc.rate_for(proc.hold_inertial_number, camp),
                       max_steps=proc.max_hold_steps, report_every=20_000, label="K0 hold", quiet=quiet,
                       unbalanced_tolerance=proc.hold_unbalanced_tolerance,
                       stress_tolerance=proc.hold_stress_tolerance, hold_steps=proc.hold_checks, info=info_h)
    o = sim.options
    o.local_damping = 0.0
    sim.options = o
    st = stress_summary(sim)
    rec = {"knob": float(knob), "mu_compaction": mu_c, "mu_rolling_compaction": mu_r_c,
           "e": void_ratio(sim), "e_after_compaction": e_c, "K0": st["K0"], "p_kPa": st["p_Pa"] / 1e3,
           "sigma_z_kPa": st["sigma_z_Pa"] / 1e3, "Z": float(sim.contact_stats()["Z"]),
           "compaction_converged": bool(ok_c), "hold_converged": bool(ok_h), "converged": bool(ok_c and ok_h),
           "compaction_steps": int(info_c.get("steps", 0)), "hold_steps": int(info_h.get("steps", 0)),
           "steps": int(sim.step_count),
           "final_servo_strain_rate_per_s": float(np.asarray(info_h["last_velocity_gradient_per_s"])[2, 2])
           if "last_velocity_gradient_per_s" in info_h else None,
           "wall_time_s": time.perf_counter() - t0, "threads": int(threads)}
    _log(quiet, f"[trial] k = {knob:.4f} (mu_c = {mu_c:.3f}, mu_r,c = {mu_r_c:.3f}): e = {rec['e']:.4f}, "
                f"K0 = {rec['K0']:.3f}, p' = {rec['p_kPa']:.2f} kPa, sigma_z = {rec['sigma_z_kPa']:.2f} kPa, "
                f"{rec['steps']} steps, {rec['wall_time_s']:.1f} s{'' if rec['converged'] else ' (NOT converged)'}")
    return sim, rec


# ------------------------------------------------------------------------------------------ search

class TargetUnreachable(ValueError):
    """The requested void ratio lies outside what the compaction-friction knob reaches."""


class SearchFailed(RuntimeError):
    """No trial landed within the tolerance in the allowed number of trials."""


def _trial_log_path(key: str) -> Path:
    return TRIAL_LOG_DIR / f"{key}.json"


def load_trial_log(key: str) -> dict:
    p = _trial_log_path(key)
    if p.is_file():
        try:
            return json.loads(p.read_text())
        except (OSError, ValueError):
            pass
    return {"key": key, "trials": []}


def _save_trial_log(key: str, log: dict) -> None:
    atomic_write_text(_trial_log_path(key), json.dumps(log, indent=1, sort_keys=True))


def _prior_points(camp: Campaign, exclude_key: Optional[str] = None) -> Tuple[List[Tuple[float, float]], bool]:
    """(knob, e) from every logged trial of this campaign/grading (any n, seed), else the built-in
    table; and whether these are this campaign's own measurements (else campaign 1's table)."""
    pts = []
    tag = f"c{camp.campaign}{'p' if camp.poly else 'm'}_"
    if TRIAL_LOG_DIR.is_dir():
        for p in sorted(TRIAL_LOG_DIR.glob(tag + "*.json")):
            if exclude_key and p.stem == exclude_key:
                continue
            try:
                log = json.loads(p.read_text())
            except (OSError, ValueError):
                continue
            if log.get("procedure_version") != PROCEDURE_VERSION:
                continue
            pts += [(t["knob"], t["e"]) for t in log.get("trials", []) if t.get("converged")]
    own = len({round(k, 3) for k, _ in pts}) >= 3
    if not own:
        table = PRIOR_KNOB_E.get((camp.campaign, camp.poly))
        own = table is not None
        pts += list(table if own else PRIOR_KNOB_E[(1, False)])
    return pts, own


def _curve(points: Sequence[Tuple[float, float]]) -> Tuple[np.ndarray, np.ndarray]:
    """Monotone (knob, e) curve through the points (binned means, then cumulative max)."""
    by: Dict[float, List[float]] = {}
    for k, e in points:
        by.setdefault(round(float(k), 3), []).append(float(e))
    ks = np.array(sorted(by))
    es = np.maximum.accumulate(np.array([np.mean(by[k]) for k in ks]))
    return ks, es


def _invert(ks: np.ndarray, es: np.ndarray, e: float) -> float:
    if e <= es[0]:
        return float(ks[0])
    if e >= es[-1]:
        return float(ks[-1])
    keep = np.concatenate([[True], np.diff(es) > 1e-9])
    return float(np.interp(e, es[keep], ks[keep]))


def _slope(ks: np.ndarray, es: np.ndarray, k: float) -> float:
    """de/dk of the prior curve near k (a positive floor keeps the secant step finite)."""
    h = 0.1
    lo, hi = max(0.0, k - h), min(KNOB_MAX, k + h)
    return max((np.interp(hi, ks, es) - np.interp(lo, ks, es)) / (hi - lo), 0.02)


def search_knob(e_target: float, evaluate: Callable[[float], dict], known: Dict[float, dict],
                prior: Sequence[Tuple[float, float]], tol: float = 0.005, max_trials: int = 8,
                quiet: bool = True) -> Tuple[float, dict]:
    """Find k with |e(k) - e_target| <= tol. `known`: knob -> trial record already made
    (reused, not counted against max_trials). Raises TargetUnreachable / SearchFailed."""
    res = dict(known)

    def ev(k: float) -> dict:
        k = round(min(max(k, 0.0), KNOB_MAX), 4)
        if k not in res:
            res[k] = evaluate(k)
        return res[k]

    def best():
        ok = [(abs(r["e"] - e_target), k) for k, r in res.items() if r.get("converged")]
        return min(ok) if ok else (math.inf, None)

    d, k_best = best()
    if d <= tol:
        return k_best, res[k_best]
    ks, es = _curve(prior)
    k = _invert(ks, es, e_target)
    runs = 0
    while runs < max_trials:
        if round(k, 4) not in res:
            runs += 1
        ev(k)
        d, k_best = best()
        if d <= tol:
            return k_best, res[k_best]
        conv = {kk: rr["e"] for kk, rr in res.items() if rr.get("converged")}
        if not conv:
            raise SearchFailed(f"the consolidation did not converge at k = {sorted(res)}; raise the step limits "
                               "(Procedure.max_compaction_steps / max_hold_steps)")
        below = [kk for kk, ee in conv.items() if ee < e_target]
        above = [kk for kk, ee in conv.items() if ee > e_target]
        if not above:
            lo = max(below)
            if lo >= KNOB_MAX:
                e_min = conv.get(0.0)
                raise TargetUnreachable(
                    f"e = {e_target} is looser than this procedure reaches: the highest compaction friction allowed "
                    f"(k = {KNOB_MAX}: mu_c = mu, mu_r,c = {MU_R_MAX}) gives e = {conv[lo]:.4f}"
                    + (f"; measured reachable range [{e_min:.4f}, {conv[lo]:.4f}]" if e_min is not None else
                       f"; measured here: e = {min(conv.values()):.4f} at k = {min(conv, key=conv.get)} ... "
                       f"{conv[lo]:.4f} at k = {KNOB_MAX}"))
            k = min(KNOB_MAX, lo + 1.5 * (e_target - conv[lo]) / _slope(ks, es, lo))
            if round(k, 4) in res:
                k = KNOB_MAX
        elif not below:
            hi = min(above)
            if hi <= 0.0:
                e_max = conv.get(KNOB_MAX)
                raise TargetUnreachable(
                    f"e = {e_target} is denser than the frictionless jamming limit of this packing: k = 0 "
                    f"(frictionless compaction) gives e = {conv[hi]:.4f}"
                    + (f"; measured reachable range [{conv[hi]:.4f}, {e_max:.4f}]" if e_max is not None else
                       f"; measured here: {conv[hi]:.4f} at k = 0 ... e = {max(conv.values()):.4f} at "
                       f"k = {max(conv, key=conv.get)}"))
            k = max(0.0, hi - 1.5 * (conv[hi] - e_target) / _slope(ks, es, hi))
            if round(k, 4) in res:
                k = 0.0
        else:
            lo, hi = max(below), min(above)
            a, b = min(lo, hi), max(lo, hi)
            if b - a < 2e-4:
                break
            if lo < hi:
                k = lo + (e_target - conv[lo]) * (hi - lo) / (conv[hi] - conv[lo])
                w = hi - lo
                k = min(max(k, lo + 0.1 * w), hi - 0.1 * w)
            else:  # non-monotone (noise): bisect
                k = 0.5 * (a + b)
            if round(k, 4) in res:
                k = 0.5 * (a + b)
    d, k_best = best()
    raise SearchFailed(f"no trial within +-{tol} of e = {e_target} after {runs} new trials; closest: k = {k_best}, "
                       f"e = {res[k_best]['e'] if k_best is not None else float('nan'):.4f} "
                       f"(trials: {sorted((kk, round(rr['e'], 4)) for kk, rr in res.items())})")


def _quick_refusal(camp: Campaign, e_target: float, prior: Sequence[Tuple[float, float]]) -> None:
    ks, es = _curve(prior)
    if e_target < es[0] - REFUSE_MARGIN:
        raise TargetUnreachable(
            f"e = {e_target} is denser than the frictionless jamming limit: frictionless K0 compaction (k = 0) gave "
            f"e = {es[0]:.3f} (measured reachable range [{es[0]:.3f}, {es[-1]:.3f}] for campaign {camp.campaign}, "
            f"{'poly' if camp.poly else 'mono'}disperse, at {camp.target_label}); random close packing of "
            "monodisperse spheres is e ~ 0.56")
    if e_target > es[-1] + REFUSE_MARGIN:
        raise TargetUnreachable(
            f"e = {e_target} is looser than this procedure reaches: the highest compaction friction allowed "
            f"(k = {KNOB_MAX}: mu_c = {camp.mu}, mu_r,c = {MU_R_MAX}) gave e = {es[-1]:.3f} (measured reachable range "
            f"[{es[0]:.3f}, {es[-1]:.3f}] for campaign {camp.campaign}, at {camp.target_label})")


# ------------------------------------------------------------------------------------------ specimen

def make_specimen(campaign_no: int, e_target: float, n: int = 2000, seed: int = 0, threads: int = 1,
                  poly: bool = False, tol: float = 0.005, max_trials: int = 8, proc: Procedure = DEFAULT_PROCEDURE,
                  quiet: bool = True, cache: bool = True):
    """A K0-consolidated specimen with |e - e_target| <= tol. Returns (sim, info) where info
    holds the chosen trial, all trials of this cloud, the campaign and the timing."""
    camp = campaign(campaign_no, poly)
    if not (isinstance(n, (int, np.integer)) and n >= 8):
        raise ValueError(f"n: must be an integer >= 8, found {n!r}")
    if not (math.isfinite(e_target) and e_target > 0):
        raise ValueError(f"e: must be finite and > 0, found {e_target!r}")
    if not (0 < tol < 0.1):
        raise ValueError(f"tol: must be in (0, 0.1), found {tol!r}")
    check_size(camp, n, seed, proc)
    key = cache_key(camp, n, seed, proc)
    prior, own_prior = _prior_points(camp, exclude_key=key)
    log = load_trial_log(key) if cache else {"key": key, "trials": []}
    log.update(key=key, procedure=PROCEDURE, procedure_version=PROCEDURE_VERSION, campaign=dataclasses.asdict(camp),
               procedure_parameters=dataclasses.asdict(proc), n=int(n), seed=int(seed), engine=engine_fingerprint())
    known = {round(t["knob"], 4): t for t in log["trials"]
             if not cache or (TRIAL_STATE_DIR / key / _trial_state_name(t["knob"])).is_file()}
    if own_prior:  # campaign 1's table is only a first guess for the others, not a reason to refuse
        _quick_refusal(camp, e_target, prior + [(t["knob"], t["e"]) for t in known.values()])
    t0 = time.perf_counter()
    cloud_box: Dict[str, Any] = {}

    def get_cloud():
        if "c" not in cloud_box:
            cloud_box["c"] = make_cloud(camp, n, seed, proc, threads, quiet=quiet, cache=cache)
        return cloud_box["c"]

    live: Dict[float, Any] = {}
    new_trials: List[dict] = []

    def evaluate(k: float) -> dict:
        sim, rec = run_trial(camp, get_cloud(), k, proc, threads, quiet=quiet)
        new_trials.append(rec)
        if cache:
            write_state_file(TRIAL_STATE_DIR / key / _trial_state_name(k), sim.get_state(),
                             {"what": "trial end state", "key": key, "knob": k})
            log["trials"] = [t for t in log["trials"] if round(t["knob"], 4) != round(k, 4)] + [rec]
            _save_trial_log(key, log)
        live.clear()
        live[round(k, 4)] = sim
        return rec

    k, rec = search_knob(e_target, evaluate, known, prior + [(t["knob"], t["e"]) for t in known.values()],
                         tol=tol, max_trials=max_trials, quiet=quiet)
    if round(k, 4) in live:
        sim = live[round(k, 4)]
    else:
        state, _ = read_state_file(TRIAL_STATE_DIR / key / _trial_state_name(k))
        sim = _sim_from_state(camp, get_cloud(), state, engine_material(camp), engine_options(0.0, threads), proc)
    trials = sorted(log["trials"] if cache else [rec], key=lambda t: t["knob"])
    info = {"campaign": camp, "e_target": float(e_target), "tol": float(tol), "n": int(n), "seed": int(seed),
            "threads": int(threads), "key": key, "chosen": rec, "trials": trials, "new_trials": new_trials,
            "cloud_cached": bool(cloud_box.get("c", {}).get("cached", True)),
            "search_wall_time_s": time.perf_counter() - t0, "procedure": proc}
    return sim, info


def check_size(camp: Campaign, n: int, seed: int = 0, proc: Procedure = DEFAULT_PROCEDURE,
               e_densest: float = 0.5, skin_fraction: float = 0.15) -> None:
    """engine_ext needs a periodic cell of at least 3 neighbour cut-offs (2 r_max (1 + skin))
    per side; raise ValueError, naming the smallest workable n, if a cube of this packing at
    e = e_densest would be narrower."""
    r = specimen_radii(camp, n, seed, proc)
    side = (np.sum(4.0 / 3.0 * np.pi * r ** 3) * (1.0 + e_densest)) ** (1.0 / 3.0)
    need = 3.0 * 2.0 * r.max() * (1.0 + skin_fraction) * 1.02
    if side < need:
        n_min = int(math.ceil(n * (need / side) ** 3 / 100.0) * 100)
        raise ValueError(f"n = {n}: too few particles for this grading (d_max = {2 * r.max() * 1e3:.3g} mm): the cell "
                         f"side would be {side * 1e3:.3g} mm at e = {e_densest}, below 3 neighbour cut-offs "
                         f"({need * 1e3:.3g} mm) that engine_ext needs; use n >= {n_min}")


def _trial_state_name(k: float) -> str:
    return f"trial_k{round(k, 4):.4f}.npz"


def _fabric(F: np.ndarray) -> dict:
    w, v = np.linalg.eigh(F)
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    v = v * np.where(v[2:3, :] < 0, -1.0, 1.0)  # sign: positive z component
    phid = math.sqrt(((w[0] - w[1]) ** 2 + (w[1] - w[2]) ** 2 + (w[2] - w[0]) ** 2) / 2.0)
    return {"tensor": F.tolist(), "principal_values": w.tolist(),
            "principal_directions_columns": v.tolist(), "Phi_d": phid,
            "major_direction_angle_from_z_deg": math.degrees(math.acos(min(1.0, abs(float(v[2, 0])))))}


def simulation_report(sim, camp: Campaign, e_target: Optional[float] = None, info: Optional[dict] = None) -> dict:
    """The specimen report (see module docstring; kPa, compression-positive)."""
    s = np.asarray(sim.stress_Pa())
    cs = sim.contact_stats()
    r = np.asarray(sim.radii_m)
    n = int(sim.n_particles)
    p = float(np.trace(s) / 3.0)
    e = void_ratio(sim)
    fs, fr = float(cs["sliding_fraction"]), float(cs["rolling_limit_fraction"])
    c = sim.contacts()
    d_pair = 2.0 * (r[c["i"]] + r[c["j"]]) / 2.0
    ov = np.asarray(c["overlap_m"]) / d_pair if len(c["i"]) else np.zeros(0)
    masses = np.asarray(sim.masses_kg)
    v = np.asarray(sim.velocities_m_per_s)
    v_rms = float(np.sqrt(np.sum(masses[:, None] * v ** 2) / np.sum(masses)))
    held = np.asarray(cs["contacts_per_particle"]) >= 2  # rattlers (0-1 contacts) move freely in their cages
    v_rms_held = float(np.sqrt(np.sum(masses[held, None] * v[held] ** 2) / np.sum(masses[held]))) if held.any() else 0.0
    d_mean = float(np.mean(2 * r))
    rho = camp.density_kg_m3
    chosen = (info or {}).get("chosen") or {}
    rate = chosen.get("final_servo_strain_rate_per_s")
    rep: Dict[str, Any] = {
        "conventions": "SI in files; stresses in kPa, COMPRESSION-POSITIVE; K0 = (sigma_x + sigma_y) / (2 sigma_z)",
        "procedure": PROCEDURE, "procedure_version": PROCEDURE_VERSION, "engine_build": engine_fingerprint(),
        "campaign": camp.campaign, "polydisperse": camp.poly, "boundary": camp.boundary,
        "target": camp.target_label, "target_Pa": camp.target_Pa,
        "n_particles": n, "e": e, "e_target": e_target,
        "e_error": (e - e_target) if e_target is not None else None,
        "porosity": e / (1 + e), "solid_fraction": 1 / (1 + e),
        "K0": float((s[0, 0] + s[1, 1]) / (2 * s[2, 2])), "p_kPa": p / 1e3,
        "q_kPa": float(s[2, 2] - 0.5 * (s[0, 0] + s[1, 1])) / 1e3,
        "sigma_x_kPa": float(s[0, 0]) / 1e3, "sigma_y_kPa": float(s[1, 1]) / 1e3, "sigma_z_kPa": float(s[2, 2]) / 1e3,
        "stress_kPa": (s / 1e3).tolist(),
        "Z": float(cs["Z"]), "Zm": float(cs["Zm"]), "n_contacts": int(cs["n_contacts"]),
        "n0": int(cs["n0"]), "n1": int(cs["n1"]),
        "unstable_particle_proportion": (int(cs["n0"]) + int(cs["n1"])) / n,
        "sliding_fraction": fs, "rolling_limit_fraction": fr,
        "Z_min_isostatic": 12.0 / (5.0 - 2.0 * fs - 2.0 * fr),
        "fabric": _fabric(np.asarray(cs["fabric"])),
        "overlap": {"definition": "s_n / d_pair, d_pair = r_i + r_j (force-carrying contacts)",
                    "mean_ratio": float(cs["mean_overlap_ratio"]), "max_ratio": float(cs["max_overlap_ratio"]),
                    "p95_ratio": float(np.percentile(ov, 95)) if ov.size else 0.0},
        "unbalanced_force_ratio": float(sim.unbalanced_force_ratio()),
        "inertial_number": {
            "definition": "I = |eps_dot| d sqrt(rho / p') (Eq. 3.32); eps_dot = the K0 servo's last vertical strain "
                          "rate before the cell was stopped; I_fluctuation uses eps_dot = v_rms / d "
                          "(mass-weighted rms fluctuating velocity of the particles with >= 2 contacts; "
                          "rattlers, listed separately, move freely in their cages)",
            "final_servo_strain_rate_per_s": rate,
            "I_final_servo": abs(rate) * d_mean * math.sqrt(rho / p) if rate is not None and p > 0 else None,
            "v_rms_fluctuation_m_per_s": v_rms_held,
            "I_fluctuation": v_rms_held * math.sqrt(rho / p) if p > 0 else None,
            "v_rms_all_particles_m_per_s": v_rms,
            "I_fluctuation_all_particles": v_rms * math.sqrt(rho / p) if p > 0 else None,
        },
        "timestep_s": float(sim.dt_s), "steps": int(sim.step_count),
        "d_mean_m": d_mean, "d_min_m": float(2 * r.min()), "d_max_m": float(2 * r.max()),
        "cell_H_m": np.asarray(sim.cell_H_m).tolist(), "volume_m3": float(sim.volume_m3),
        "thesis": thesis_reference(camp.campaign, e_target, camp.poly),
    }
    if camp.poly:
        cpp = np.asarray(cs["contacts_per_particle"])
        d = 2 * r
        edges = np.quantile(d, [0, 0.25, 0.5, 0.75, 1.0])
        cls = []
        for a, b in zip(edges[:-1], edges[1:]):
            m = (d >= a) & (d <= b)
            cls.append({"d_from_m": float(a), "d_to_m": float(b), "n": int(m.sum()),
                        "Z": float(cpp[m].mean()), "unstable_proportion": float(np.mean(cpp[m] <= 1))})
        rep["size_classes_by_number_quartile"] = cls
    if info and "trials" in info:
        ch = info["chosen"]
        rep["compaction"] = {"knob": ch["knob"], "mu_compaction": ch["mu_compaction"],
                             "mu_rolling_compaction": ch["mu_rolling_compaction"],
                             "e_after_compaction": ch["e_after_compaction"], "converged": ch["converged"],
                             "compaction_steps": ch["compaction_steps"], "hold_steps": ch["hold_steps"]}
        rep["trials"] = [{k: t[k] for k in ("knob", "e", "K0", "p_kPa", "steps", "wall_time_s", "converged")}
                         for t in info["trials"]]
        rep["seed"] = info["seed"]
        rep["threads"] = info["threads"]
        rep["search_wall_time_s"] = info["search_wall_time_s"]
        rep["trials_run_now"] = len(info["new_trials"])
        rep["trials_run_now_wall_time_s"] = float(sum(t["wall_time_s"] for t in info["new_trials"]))
        rep["all_trials_of_this_cloud_wall_time_s"] = float(sum(t["wall_time_s"] for t in info["trials"]))
        rep["e_tolerance"] = info["tol"]
    th = rep["thesis"]
    if "K0" in th:
        rep["comparison"] = {"K0_minus_thesis": rep["K0"] - th["K0"], "e_minus_thesis": e - th["e"],
                             "n_particles_thesis": th["n_particles"]}
    return rep


def _material_record(camp: Campaign, sim) -> dict:
    return {"density_kg_per_m3": camp.density_kg_m3, "E_Pa": camp.young_Pa, "nu": camp.poisson_nu,
            "mu_s": camp.mu, "mu_d": camp.mu, "restitution": camp.restitution, "r_k": camp.r_k,
            "mu_r": camp.mu_rolling, "wall_E_Pa": camp.wall_E_Pa,
            "engine": {"material": _material_dict(sim.material), "options": _options_dict(sim.options),
                       "steps_per_cycle_N": float(sim.timestep_record["steps_per_cycle_N"]),
                       "dt_s": float(sim.dt_s), "damping_ratio": float(sim.damping_ratio)}}


def contact_history(state: dict) -> ContactHistory:
    """The contact history of an engine state: active pairs, shift = image, ft/mr on i, flags."""
    act = (np.asarray(state["pair_flags"]) & 1) == 1
    fl = np.asarray(state["pair_flags"])[act]
    flags = np.where(fl & 2, FLAG_SLIDING, 0) | np.where(fl & 4, FLAG_ROLLING_LIMIT, 0)
    ij = np.asarray(state["pair_ij"])[act]
    return ContactHistory(i=ij[:, 0].astype(np.int64), j=ij[:, 1].astype(np.int64),
                          shift=np.asarray(state["pair_image"])[act],
                          ft_N=np.asarray(state["pair_tangential_force_N"])[act],
                          mr_Nm=np.asarray(state["pair_rolling_moment_Nm"])[act], flags=flags)


def save_simulation(sim, path, camp: Campaign, procedure: str = PROCEDURE, parameters: Optional[dict] = None,
                    seed: Optional[int] = None, with_state: bool = True) -> Path:
    """Write sim to a dem-specimen file (+ the exact engine-state sidecar if with_state)."""
    ee = _ee()
    path = Path(path)
    state = sim.get_state()
    prov_extra = {}
    if with_state:
        sp = state_path_for(path)
        digest = write_state_file(sp, state, {"engine_version": f"engine_ext {ee.__version__}",
                                              "specimen_file": path.name})
        prov_extra["engine_state"] = {"file": sp.name, "sha256": digest, "format": STATE_FORMAT,
                                      "state_version": int(state["state_version"]),
                                      "restore": "studies.specimen.load_simulation(path): builds the Simulation "
                                                 "from material['engine'] and calls set_state (bitwise resume)"}
    spec = Specimen(positions_m=state["positions_m"], radii_m=np.asarray(sim.radii_m),
                    cell_H_m=state["cell_H_m"], velocities_m_per_s=state["velocities_m_per_s"],
                    spins_rad_per_s=state["spins_rad_per_s"], periodic=(True, True, True),
                    cell_L_per_s=np.asarray(sim.velocity_gradient_per_s), stress_Pa=np.asarray(sim.stress_Pa()),
                    material=_material_record(camp, sim), contacts=contact_history(state),
                    provenance=make_provenance(procedure, parameters or {}, seed=seed,
                                               engine_version=f"engine_ext {ee.__version__}", **prov_extra))
    spec.save(str(path))
    return path


def load_simulation(path, threads: Optional[int] = None, exact: Optional[bool] = None):
    """Rebuild an engine_ext Simulation from a specimen file.

    exact=None: restore the exact engine state when the sidecar is recorded (verified), else
    rebuild from the specimen alone. exact=True: require the sidecar (EngineStateError if
    missing or corrupted). exact=False: ignore it. The specimen itself is verified by
    studies.specimen_io.load_specimen (SpecimenFileError on damage)."""
    ee = _ee()
    spec = load_specimen(str(path))
    if not all(spec.periodic) or spec.walls:
        raise ValueError(f"{path}: load_simulation supports fully periodic specimens without walls")
    eng = spec.material.get("engine") or {}
    m = dict(eng.get("material") or {})
    if not m:
        mat = spec.material
        mu_s = float(mat.get("mu_s", 0.5))
        m = {"density_kg_m3": float(mat.get("density_kg_per_m3", 2650.0)), "young_Pa": float(mat.get("E_Pa", 1e8)),
             "restitution": float(mat.get("restitution", 0.3)), "stiffness_ratio": float(mat.get("r_k", 1.0)),
             "mu_static": mu_s, "mu_dynamic": float(mat.get("mu_d", mu_s)), "mu_rolling": float(mat.get("mu_r", 0.0))}
    if spec.density_kg_per_m3 is not None and np.ptp(spec.density_kg_per_m3) > 0:
        raise ValueError(f"{path}: per-particle densities differ; engine_ext has one material")
    material = ee.material(**m)
    o = dict(eng.get("options") or {"rolling": True, "twisting": True, "local_damping": 0.0})
    if threads is not None:
        o["threads"] = int(threads)
    if "gravity_m_per_s2" in o:
        o["gravity_m_per_s2"] = tuple(o["gravity_m_per_s2"])
    options = ee.options(**o)
    N = float(eng.get("steps_per_cycle_N", 15.0))
    sim = ee.simulation(spec.positions_m, spec.radii_m, spec.cell_H_m, material=material, options=options,
                        steps_per_cycle_N=N)
    rec = spec.provenance.get("engine_state")
    if exact is None:
        exact = bool(rec)
    if exact:
        if not rec:
            raise EngineStateError(f"{path}: no engine state recorded in this specimen (provenance['engine_state'])")
        # the sidecar next to this file (FILE.engine_state.npz), else the name recorded at save time;
        # the SHA-256 recorded in the specimen decides whether it belongs to it
        cands = [state_path_for(path), Path(path).with_name(rec["file"])]
        sp = next((c for c in cands if c.is_file()), cands[0])
        state, _ = read_state_file(sp, expect_sha256=rec["sha256"])
        if state["positions_m"].shape != spec.positions_m.shape or \
                state["positions_m"].tobytes() != spec.positions_m.tobytes():
            raise EngineStateError(f"{path}: engine-state positions differ from the specimen's")
        sim.set_state(state)
        return sim
    # Rebuild from the specimen alone: the pair list comes from the engine's neighbour search at
    # construction; each pair found in the specimen's contact history gets its stored tangential
    # force, rolling moment and flags back (normal force of the previous step = k_n * overlap).
    st = sim.get_state()
    st["velocities_m_per_s"] = np.array(spec.velocities_m_per_s)
    st["spins_rad_per_s"] = np.array(spec.spins_rad_per_s)
    c = spec.contacts
    lookup = {(int(a), int(b), tuple(int(x) for x in s)): q for q, (a, b, s) in enumerate(zip(c.i, c.j, c.shift))}
    ij, img = st["pair_ij"], st["pair_image"]
    flags, scal = st["pair_flags"].copy(), st["pair_scalars"].copy()
    ft, mr = st["pair_tangential_force_N"].copy(), st["pair_rolling_moment_Nm"].copy()
    H = spec.cell_H_m
    for p in range(len(flags)):
        key = (int(ij[p, 0]), int(ij[p, 1]), tuple(int(x) for x in img[p]))
        q = lookup.get(key)
        if q is None:
            continue
        f = int(c.flags[q])
        flags[p] = 1 | (2 if f & FLAG_SLIDING else 0) | (4 if f & FLAG_ROLLING_LIMIT else 0)
        ft[p], mr[p] = c.ft_N[q], c.mr_Nm[q]
        l = spec.positions_m[key[1]] + H @ np.array(key[2], float) - spec.positions_m[key[0]]
        scal[p, 0] = max(0.0, scal[p, 2] * (spec.radii_m[key[0]] + spec.radii_m[key[1]] - np.linalg.norm(l)))
        scal[p, 1] = 0.0
    st.update(pair_flags=flags, pair_scalars=scal, pair_tangential_force_N=ft, pair_rolling_moment_Nm=mr)
    if spec.stress_Pa is not None:  # what stress_Pa() reports until the first step recomputes it
        st["stress_Pa"] = np.array(spec.stress_Pa)
    sim.set_state(st)
    if np.any(spec.cell_L_per_s != 0):
        sim.set_velocity_gradient(spec.cell_L_per_s)
    return sim


def specimen_report_from_file(path) -> dict:
    """Report of a saved specimen (rebuilt exactly when possible)."""
    spec = load_specimen(str(path))
    params = spec.provenance.get("parameters") or {}
    c = int(params.get("campaign", 1))
    camp = campaign(c, bool(params.get("poly", False)))
    sim = load_simulation(path)
    chosen = (params.get("search") or {}).get("chosen")
    rep = simulation_report(sim, camp, params.get("e_target"), {"chosen": chosen} if chosen else None)
    rep["file"] = str(path)
    rep["provenance"] = {k: spec.provenance.get(k) for k in ("procedure", "seed", "engine_version", "created_utc",
                                                              "git_commit", "engine_state")}
    if chosen:
        rep["compaction"] = chosen
    return rep


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if dataclasses.is_dataclass(x):
        return _jsonable(dataclasses.asdict(x))
    return x


def write_json(path, obj) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_jsonable(obj), indent=1, sort_keys=True) + "\n")


def build(campaign_no: int, e_target: float, n: int, out, report: Optional[str] = None, seed: int = 0,
          threads: int = 1, poly: bool = False, tol: float = 0.005, quiet: bool = False,
          max_trials: int = 8, cache: bool = True) -> dict:
    """make_specimen + save (specimen, engine-state sidecar, optional JSON report). Returns the report."""
    t0 = time.perf_counter()
    sim, info = make_specimen(campaign_no, e_target, n=n, seed=seed, threads=threads, poly=poly, tol=tol,
                              max_trials=max_trials, quiet=quiet, cache=cache)
    camp = info["campaign"]
    rep = simulation_report(sim, camp, e_target, info)
    params = {"campaign": campaign_no, "poly": poly, "e_target": e_target, "e_tolerance": tol, "n": n,
              "threads": threads, "campaign_parameters": dataclasses.asdict(camp),
              "procedure_parameters": dataclasses.asdict(info["procedure"]),
              "procedure_version": PROCEDURE_VERSION, "engine_build": engine_fingerprint(),
              "knob": {"definition": "k<=1: mu_c = k mu, mu_r,c = 0; k>1: mu_c = mu, mu_r,c = (k-1)^2 MU_R_MAX",
                       "MU_R_MAX": MU_R_MAX, "KNOB_MAX": KNOB_MAX},
              "search": {"chosen": info["chosen"], "trials": info["trials"], "cache_key": info["key"]},
              "report": {k: rep[k] for k in ("e", "K0", "p_kPa", "sigma_z_kPa", "Z", "Zm",
                                             "unbalanced_force_ratio")}}
    save_simulation(sim, out, camp, parameters=_jsonable(params), seed=seed)
    rep["file"] = str(out)
    rep["engine_state_file"] = str(state_path_for(out))
    rep["total_wall_time_s"] = time.perf_counter() - t0
    if report:
        write_json(report, rep)
    return rep


# ------------------------------------------------------------------------------------------ quick / family

def quick_specimen(campaign_no: int, e: float, n: int = 2000, seed: int = 0, poly: bool = False,
                   threads: int = 1, quiet: bool = True) -> Path:
    """Path of a cached quick specimen (results/specimens/quick/...), made on first use
    (reproducible from the seed: the same cloud, trials and search)."""
    tag = f"c{campaign_no}{'p' if poly else ''}_e{e:.3f}_n{n}_s{seed}"
    path = RESULTS_DIR / "quick" / f"{tag}.npz"
    if path.is_file():
        try:
            meta = read_meta(str(path))
            prm = (meta.get("provenance") or {}).get("parameters") or {}
            if prm.get("procedure_version") == PROCEDURE_VERSION:
                load_specimen(str(path))
                return path
        except SpecimenFileError:
            pass
    build(campaign_no, e, n, path, report=str(path.with_suffix(".report.json")), seed=seed, threads=threads,
          poly=poly, quiet=quiet)
    return path


FAMILY_SIZES = (1000, 2000, 4000, 8000, 16000)


def family(campaign_no: int, e: float, out_dir, sizes: Sequence[int] = FAMILY_SIZES, seed: int = 0,
           threads: int = 1, poly: bool = False, quiet: bool = False) -> dict:
    """The same procedure at several sizes (size-effect study). Writes one specimen + report
    per size and DIR/family.json (e, K0, Z, Zm, p', time per size)."""
    out_dir = Path(out_dir)
    rows = []
    for n in sizes:
        f = out_dir / f"c{campaign_no}{'p' if poly else ''}_e{e:.3f}_n{n}_s{seed}.npz"
        rep = build(campaign_no, e, int(n), f, report=str(f.with_suffix(".report.json")), seed=seed,
                    threads=threads, poly=poly, quiet=quiet)
        rows.append({k: rep.get(k) for k in ("n_particles", "e", "K0", "p_kPa", "sigma_z_kPa", "Z", "Zm",
                                             "unstable_particle_proportion", "unbalanced_force_ratio",
                                             "total_wall_time_s", "trials_run_now",
                                             "all_trials_of_this_cloud_wall_time_s", "file")})
        rows[-1]["Phi_d"] = rep["fabric"]["Phi_d"]
        write_json(out_dir / "family.json", {"campaign": campaign_no, "e_target": e, "seed": seed, "rows": rows})
    return {"campaign": campaign_no, "e_target": e, "rows": rows}


# ------------------------------------------------------------------------------------------ YADE and VTK

def yade_round_trip(specimen_path, yade_path) -> dict:
    """Specimen -> YADE scene (studies.yade_io.specimen_to_yade) -> O.save(yade_path) ->
    O.reset -> O.load -> specimen_from_yade; returns the largest differences. Needs YADE in
    this process (plain python3 works: studies.yade_io.import_yade adds the Debian path)."""
    from studies.yade_io import import_yade, specimen_from_yade, specimen_to_yade
    y = import_yade()
    O = y.O
    spec = load_specimen(str(specimen_path))
    ids = specimen_to_yade(spec, O)
    O.save(str(yade_path))
    O.reset()
    O.load(str(yade_path))
    back = specimen_from_yade(O, include_contacts=False, procedure="studies.specimen.yade_round_trip")
    order = np.argsort(ids["sphere_ids"])
    rel = lambda a, b: float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))  # noqa: E731
    out = {"yade_file": str(yade_path), "n_particles": back.n_particles, "n_yade_bodies": len(O.bodies),
           "positions_rel_diff": rel(back.positions_m, spec.positions_m[order]),
           "radii_rel_diff": rel(back.radii_m, spec.radii_m[order]),
           "velocities_max_abs_diff": float(np.max(np.abs(back.velocities_m_per_s - spec.velocities_m_per_s[order]))),
           "cell_H_equal": bool(np.array_equal(back.cell_H_m, spec.cell_H_m)),
           "void_ratio_specimen": spec.summary()["void_ratio"], "void_ratio_yade": back.summary()["void_ratio"],
           "yade_material": ids["material_used"]}
    return out


def export_vtk(specimen_path, base, binary: bool = False) -> Tuple[str, str]:
    """ParaView files BASE_spheres.vtk (with per-particle contact count) and BASE_cell.vtk."""
    from studies.vtk_export import export_specimen_vtk
    spec = load_specimen(str(specimen_path))
    cnt = np.zeros(spec.n_particles)
    c = spec.contacts
    if len(c):
        np.add.at(cnt, c.i, 1)
        np.add.at(cnt, c.j[c.j >= 0], 1)
    return export_specimen_vtk(spec, str(base), binary=binary, scalars={"n_contacts": cnt})


# ------------------------------------------------------------------------------------------ CLI

def _print_report(rep: dict) -> None:
    th = rep.get("thesis", {})
    fab = rep["fabric"]
    lines = [
        f"campaign {rep['campaign']}{' (polydisperse)' if rep['polydisperse'] else ''}: {rep['n_particles']} particles, "
        f"{rep['boundary'].split(':')[0]}",
        f"  e = {rep['e']:.4f} (target {rep['e_target']}), K0 = {rep['K0']:.3f}, p' = {rep['p_kPa']:.2f} kPa, "
        f"sigma_z = {rep['sigma_z_kPa']:.2f} kPa, q = {rep['q_kPa']:.2f} kPa",
        f"  Z = {rep['Z']:.3f}, Zm = {rep['Zm']:.3f}, unstable = {rep['unstable_particle_proportion']:.3f}, "
        f"f_s = {rep['sliding_fraction']:.3f}, f_r = {rep['rolling_limit_fraction']:.3f}",
        f"  Phi_d = {fab['Phi_d']:.4f}, fabric principal values {np.round(fab['principal_values'], 4).tolist()}, "
        f"major direction {fab['major_direction_angle_from_z_deg']:.1f} deg from z",
        f"  overlap mean {rep['overlap']['mean_ratio']:.2e}, max {rep['overlap']['max_ratio']:.2e}; "
        f"unbalanced force ratio {rep['unbalanced_force_ratio']:.2e}; I(final servo) "
        f"{rep['inertial_number']['I_final_servo']}, I(fluct) {rep['inertial_number']['I_fluctuation']:.2e}",
    ]
    if "K0" in th:
        lines.append(f"  thesis: e = {th['e']}, K0 = {th['K0']}, {th['n_particles']} particles")
    elif th:
        lines.append(f"  thesis: {json.dumps({k: v for k, v in th.items() if k != 'note'})}")
    if "total_wall_time_s" in rep:
        lines.append(f"  wall time {rep['total_wall_time_s']:.1f} s ({rep.get('trials_run_now', 0)} new trials, "
                     f"{rep.get('trials_run_now_wall_time_s', 0):.1f} s; all trials of this cloud "
                     f"{rep.get('all_trials_of_this_cloud_wall_time_s', 0):.1f} s)")
    print("\n".join(lines), flush=True)


def _make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python3 -m studies.specimen",
                                 description="K0-consolidated periodic specimen at a target void ratio "
                                             "(subcommands: family, report, yade, vtk, quick)")
    ap.add_argument("--campaign", type=int, choices=(1, 2, 3), required=True)
    ap.add_argument("--e", type=float, required=True, help="target void ratio at the end of K0 consolidation")
    ap.add_argument("--n", type=int, default=2000, help="particle count (16672 for the thesis e = 0.79 size)")
    ap.add_argument("--out", required=True, help="specimen file (.npz); FILE.engine_state.npz is written beside it")
    ap.add_argument("--report", help="write the JSON report here")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--poly", action="store_true", help="campaign-3 Toyoura grading (campaigns 2 and 3)")
    ap.add_argument("--tol", type=float, default=0.005, help="tolerance on e (default 0.005)")
    ap.add_argument("--max-trials", type=int, default=8)
    ap.add_argument("--no-cache", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    return ap


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    cmd = argv[0] if argv and argv[0] in ("family", "report", "yade", "vtk", "quick") else None
    try:
        if cmd == "family":
            ap = argparse.ArgumentParser(prog="python3 -m studies.specimen family")
            ap.add_argument("--campaign", type=int, choices=(1, 2, 3), required=True)
            ap.add_argument("--e", type=float, required=True)
            ap.add_argument("--out", required=True, help="output folder")
            ap.add_argument("--sizes", default=",".join(map(str, FAMILY_SIZES)))
            ap.add_argument("--seed", type=int, default=0)
            ap.add_argument("--threads", type=int, default=1)
            ap.add_argument("--poly", action="store_true")
            ap.add_argument("--quiet", action="store_true")
            a = ap.parse_args(argv[1:])
            res = family(a.campaign, a.e, a.out, [int(s) for s in a.sizes.split(",")], seed=a.seed,
                         threads=a.threads, poly=a.poly, quiet=a.quiet)
            print(json.dumps(_jsonable(res), indent=1))
        elif cmd == "report":
            ap = argparse.ArgumentParser(prog="python3 -m studies.specimen report")
            ap.add_argument("path")
            ap.add_argument("--out")
            a = ap.parse_args(argv[1:])
            rep = specimen_report_from_file(a.path)
            _print_report(rep)
            if a.out:
                write_json(a.out, rep)
        elif cmd == "yade":
            ap = argparse.ArgumentParser(prog="python3 -m studies.specimen yade")
            ap.add_argument("path")
            ap.add_argument("yade_out", help="scene file (.yade.gz or .xml)")
            a = ap.parse_args(argv[1:])
            print(json.dumps(_jsonable(yade_round_trip(a.path, a.yade_out)), indent=1))
        elif cmd == "vtk":
            ap = argparse.ArgumentParser(prog="python3 -m studies.specimen vtk")
            ap.add_argument("path")
            ap.add_argument("base")
            ap.add_argument("--binary", action="store_true")
            a = ap.parse_args(argv[1:])
            print("\n".join(export_vtk(a.path, a.base, a.binary)))
        elif cmd == "quick":
            ap = argparse.ArgumentParser(prog="python3 -m studies.specimen quick")
            ap.add_argument("--campaign", type=int, choices=(1, 2, 3), required=True)
            ap.add_argument("--e", type=float, required=True)
            ap.add_argument("--n", type=int, default=2000)
            ap.add_argument("--seed", type=int, default=0)
            ap.add_argument("--poly", action="store_true")
            ap.add_argument("--threads", type=int, default=1)
            a = ap.parse_args(argv[1:])
            print(quick_specimen(a.campaign, a.e, a.n, a.seed, a.poly, a.threads, quiet=False))
        else:
            a = _make_parser().parse_args(argv)
            rep = build(a.campaign, a.e, a.n, a.out, report=a.report, seed=a.seed, threads=a.threads, poly=a.poly,
                        tol=a.tol, quiet=a.quiet, max_trials=a.max_trials, cache=not a.no_cache)
            _print_report(rep)
    except TargetUnreachable as exc:
        print(f"refused: {exc}", file=sys.stderr)
        return 2
    except SearchFailed as exc:
        print(f"search failed: {exc}", file=sys.stderr)
        return 3
    except SpecimenFileError as exc:
        print(f"bad specimen file: {exc}", file=sys.stderr)
        return 4
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
