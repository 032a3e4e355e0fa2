"""The preparation procedure (studies.specimen, steps 1-4): its numbers (Procedure), the
compaction-friction knob, the cached gas-compressed cloud and one trial of K0 compaction and
hold at a knob value."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from typing import Optional, Tuple

import numpy as np

import engine_ext as ee
from engine_ext import state_io
from engine_ext.atomic_io import atomic_savez

from studies.core.parameters import PREPARATION_SKIN_FRACTION, Campaign
from studies.physics import inertial
from studies.specimen import engine_build
from studies.specimen.cache import SpecimenCache

PROCEDURE = "studies.specimen.k0_compaction_friction_search"
PROCEDURE_VERSION = 2     # 2: first guesses from the built-in table only (search.prior_points)
KNOB_MAX = 2.0
MU_R_MAX = 1.0  # rolling friction during compaction at k = KNOB_MAX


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
        """Strain rate (1/s) giving inertial number I (Eq. 3.32) at the campaign's target stress."""
        return inertial.max_strain_rate_per_s(camp.diameter_m, camp.density_kg_m3, camp.target_Pa, inertial_number)


DEFAULT_PROCEDURE = Procedure()
# Named preparations (campaign 1's --preparation). 'slow': every stage at I <= 1e-4 and no local
# damping (issue 9's preparation cell), against the default's I = 1e-3 compaction with 0.2 damping.
PREPARATIONS = {
    "k0_search": DEFAULT_PROCEDURE,
    "slow": dataclasses.replace(DEFAULT_PROCEDURE, gas_inertial_number=1e-4, compaction_inertial_number=1e-4,
                                local_damping=0.0),
}


def preparation_procedure(name: str) -> Procedure:
    if name not in PREPARATIONS:
        raise ValueError(f"preparation = {name!r}: allowed {', '.join(PREPARATIONS)}")
    return PREPARATIONS[name]


def compaction_friction(knob: float, camp: Campaign) -> Tuple[float, float]:
    """(mu_c, mu_r,c) used during K0 compaction for knob k in [0, KNOB_MAX] (studies.specimen)."""
    if not (0.0 <= knob <= KNOB_MAX):
        raise ValueError(f"knob: must be in [0, {KNOB_MAX}], found {knob}")
    if knob <= 1.0:
        return knob * camp.mu, 0.0
    return camp.mu, (knob - 1.0) ** 2 * MU_R_MAX


def specimen_radii(camp: Campaign, n: int, seed: int, proc: Procedure = DEFAULT_PROCEDURE) -> np.ndarray:
    if camp.poly:
        from studies.physics.grading import sample_diameters, toyoura_campaign3
        table, _ = toyoura_campaign3(target_mean_m=camp.diameter_m, definition="d50_mass")
        return 0.5 * sample_diameters(table, n, seed, method=proc.size_method)
    return np.full(n, 0.5 * camp.diameter_m)


def engine_options(local_damping: float, threads: int = 1):
    return ee.options(rolling=True, twisting=True, local_damping=local_damping, threads=int(threads),
                      skin_fraction=PREPARATION_SKIN_FRACTION)


def void_ratio(sim) -> float:
    r = np.asarray(sim.radii_m)
    return float(sim.volume_m3 / np.sum(4.0 / 3.0 * np.pi * r ** 3) - 1.0)


def engine_fingerprint() -> str:
    """The engine build string trials and specimens are keyed by: the binary's SHA-256, or the
    string first registered for a build that moves the same (studies.specimen.engine_build), so
    that a refactor which changes no number keeps the caches, and any change of the force loop
    still changes the trajectories' key."""
    return engine_build.engine_build()


def cache_key(camp: Campaign, n: int, seed: int, proc: Procedure = DEFAULT_PROCEDURE) -> str:
    blob = json.dumps({"procedure": PROCEDURE, "version": PROCEDURE_VERSION, "campaign": camp.key_record(),
                       "proc": dataclasses.asdict(proc), "n": int(n), "seed": int(seed),
                       "knob": [KNOB_MAX, MU_R_MAX], "engine": engine_fingerprint()}, sort_keys=True)
    tag = f"c{camp.campaign}{'p' if camp.poly else 'm'}_n{n}_s{seed}"
    return tag + "_" + hashlib.sha256(blob.encode()).hexdigest()[:12]


def log(quiet: bool, msg: str) -> None:
    if not quiet:
        print(msg, flush=True)


def make_cloud(camp: Campaign, n: int, seed: int, cache: SpecimenCache, proc: Procedure = DEFAULT_PROCEDURE,
               threads: int = 1, quiet: bool = True, store: bool = True) -> dict:
    """Steps 1-2: the seeded cloud compressed (gas phase) to proc.gas_solid_fraction.
    Returns {x, r, H (of the raw cloud), state (engine state after the gas phase)}; kept in
    the cache's trial states unless store is False."""
    from studies.specimen.prepare import random_cloud
    key = cache_key(camp, n, seed, proc)
    path = cache.trial_state(key, "cloud.npz")
    if store and path.is_file():
        try:
            state, _, _ = state_io.load(path)
            with np.load(path.with_name("cloud_build.npz"), allow_pickle=False) as z:
                return {"x": z["x"], "r": z["r"], "H": z["H"], "state": state, "cached": True}
        except (OSError, KeyError, ValueError):   # StateFileError is a ValueError: make it again
            pass
    t0 = time.perf_counter()
    x, r, H = random_cloud(n, specimen_radii(camp, n, seed, proc), solid_fraction=proc.cloud_solid_fraction, seed=seed)
    sim = ee.simulation(x, r, H, material=camp.material(0.0, 0.0),
                        options=engine_options(proc.local_damping, threads), steps_per_cycle_N=proc.steps_per_cycle_N)
    phi0 = 1.0 / (1.0 + void_ratio(sim))
    rate = proc.rate_for(proc.gas_inertial_number, camp)
    steps = int(math.ceil(math.log(proc.gas_solid_fraction / phi0) / (3.0 * rate * sim.dt_s)))
    sim.set_velocity_gradient(-rate * np.eye(3))
    sim.run(steps)
    sim.set_velocity_gradient(np.zeros((3, 3)))
    state = sim.get_state()
    log(quiet, f"[cloud] n = {n}, seed {seed}: compressed to solid fraction {1 / (1 + void_ratio(sim)):.3f} "
               f"in {steps} steps at {rate:.3g} 1/s, {sim.contact_stats()['n_contacts']} contacts, "
               f"{time.perf_counter() - t0:.1f} s")
    if store:
        atomic_savez(path.with_name("cloud_build.npz"), {"x": x, "r": r, "H": H}, compressed=True)
        state_io.save(path, state, {"what": "cloud after gas compression", "key": key})
    return {"x": x, "r": r, "H": H, "state": state, "cached": False}


def sim_from_state(cloud: dict, state: dict, material, options, proc: Procedure = DEFAULT_PROCEDURE):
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
    from studies.specimen.prepare import consolidate
    mu_c, mu_r_c = compaction_friction(knob, camp)
    t0 = time.perf_counter()
    sim = sim_from_state(cloud, cloud["state"], camp.material(mu_c, mu_r_c), engine_options(proc.local_damping, threads),
                         proc)
    info_c, info_h = {}, {}
    ok_c = consolidate(sim, camp.target_Pa, axes=(False, False, True), on_mean_stress=camp.on_mean_stress,
                       max_strain_rate_per_s=proc.rate_for(proc.compaction_inertial_number, camp),
                       max_steps=proc.max_compaction_steps, report_every=20_000, label=f"compaction k={knob:.4f}",
                       quiet=quiet, unbalanced_tolerance=proc.compaction_unbalanced_tolerance,
                       stress_tolerance=proc.compaction_stress_tolerance, hold_steps=proc.compaction_hold_checks,
                       info=info_c)
    e_c = void_ratio(sim)
    sim.material = camp.material()  # study friction restored
    ok_h = consolidate(sim, camp.target_Pa, axes=(False, False, True), on_mean_stress=camp.on_mean_stress,
                       max_strain_rate_per_s=proc.rate_for(proc.hold_inertial_number, camp),
                       max_steps=proc.max_hold_steps, report_every=20_000, label="K0 hold", quiet=quiet,
                       unbalanced_tolerance=proc.hold_unbalanced_tolerance,
                       stress_tolerance=proc.hold_stress_tolerance, hold_steps=proc.hold_checks, info=info_h)
    o = sim.options
    o.local_damping = 0.0
    sim.options = o
    st = stress_summary(sim)
    last_L: Optional[np.ndarray] = info_h.get("last_velocity_gradient_per_s")
    rec = {"knob": float(knob), "mu_compaction": mu_c, "mu_rolling_compaction": mu_r_c,
           "e": void_ratio(sim), "e_after_compaction": e_c, "K0": st["K0"], "p_kPa": st["p_Pa"] / 1e3,
           "sigma_z_kPa": st["sigma_z_Pa"] / 1e3, "Z": float(sim.contact_stats()["Z"]),
           "compaction_converged": bool(ok_c), "hold_converged": bool(ok_h), "converged": bool(ok_c and ok_h),
           "compaction_steps": int(info_c.get("steps", 0)), "hold_steps": int(info_h.get("steps", 0)),
           "steps": int(sim.step_count),
           "final_servo_strain_rate_per_s": None if last_L is None else float(np.asarray(last_L)[2, 2]),
           "wall_time_s": time.perf_counter() - t0, "threads": int(threads)}
    log(quiet, f"[trial] k = {knob:.4f} (mu_c = {mu_c:.3f}, mu_r,c = {mu_r_c:.3f}): e = {rec['e']:.4f}, "
               f"K0 = {rec['K0']:.3f}, p' = {rec['p_kPa']:.2f} kPa, sigma_z = {rec['sigma_z_kPa']:.2f} kPa, "
               f"{rec['steps']} steps, {rec['wall_time_s']:.1f} s{'' if rec['converged'] else ' (NOT converged)'}")
    return sim, rec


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


def trial_state_name(k: float) -> str:
    return f"trial_k{round(k, 4):.4f}.npz"
