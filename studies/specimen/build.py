"""Making and keeping specimens: build (search + save + report), the cached quick specimens,
and a family of sizes (size-effect study)."""
from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Optional, Sequence

from studies.specimen.cache import SpecimenCache, specimen_name
from studies.specimen.files import save_simulation, state_path_for
from studies.specimen.format import SpecimenFileError, load_specimen, read_meta
from studies.specimen.procedure import (DEFAULT_PROCEDURE, KNOB_MAX, MU_R_MAX, PROCEDURE_VERSION, Procedure,
                                        engine_fingerprint)
from studies.specimen.report import jsonable, simulation_report, write_json
from studies.specimen.search import make_specimen

def build(campaign_no: int, e_target: float, n: int, out, report: Optional[str] = None, seed: int = 0,
          threads: int = 1, poly: bool = False, tol: float = 0.005, quiet: bool = False,
          max_trials: int = 8, cache: Optional[SpecimenCache] = None, store: bool = True,
          proc: Procedure = DEFAULT_PROCEDURE) -> dict:
    """make_specimen + save (specimen, engine-state sidecar, optional JSON report). Returns the report.
    cache: where the search's cloud and trials are kept (default SpecimenCache.default())."""
    t0 = time.perf_counter()
    sim, info = make_specimen(campaign_no, e_target, n=n, seed=seed, threads=threads, poly=poly, tol=tol,
                              max_trials=max_trials, quiet=quiet, cache=cache, store=store, proc=proc)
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
    save_simulation(sim, out, camp, parameters=jsonable(params), seed=seed)
    rep["file"] = str(out)
    rep["engine_state_file"] = str(state_path_for(out))
    rep["total_wall_time_s"] = time.perf_counter() - t0
    if report:
        write_json(report, rep)
    return rep


def quick_specimen(campaign_no: int, e: float, n: int = 2000, seed: int = 0, poly: bool = False,
                   threads: int = 1, quiet: bool = True, cache: Optional[SpecimenCache] = None) -> Path:
    """Path of a cached quick specimen (<cache>/quick/..., default results/specimens/quick/),
    made on first use (reproducible from the seed: the same cloud, trials and search)."""
    cache = cache or SpecimenCache.default()
    path = cache.quick_path(campaign_no, e, n, seed, poly)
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
          poly=poly, quiet=quiet, cache=cache)
    return path


FAMILY_SIZES = (1000, 2000, 4000, 8000, 16000)


def family(campaign_no: int, e: float, out_dir, sizes: Sequence[int] = FAMILY_SIZES, seed: int = 0,
           threads: int = 1, poly: bool = False, quiet: bool = False, cache: Optional[SpecimenCache] = None) -> dict:
    """The same procedure at several sizes (size-effect study). Writes one specimen + report
    per size and DIR/family.json (e, K0, Z, Zm, p', time per size)."""
    out_dir = Path(out_dir)
    rows = []
    for n in sizes:
        f = out_dir / specimen_name(campaign_no, e, n, seed, poly)
        rep = build(campaign_no, e, int(n), f, report=str(f.with_suffix(".report.json")), seed=seed,
                    threads=threads, poly=poly, quiet=quiet, cache=cache)
        rows.append({k: rep.get(k) for k in ("n_particles", "e", "K0", "p_kPa", "sigma_z_kPa", "Z", "Zm",
                                             "unstable_particle_proportion", "unbalanced_force_ratio",
                                             "total_wall_time_s", "trials_run_now",
                                             "all_trials_of_this_cloud_wall_time_s", "file")})
        rows[-1]["Phi_d"] = rep["fabric"]["Phi_d"]
        write_json(out_dir / "family.json", {"campaign": campaign_no, "e_target": e, "seed": seed, "rows": rows})
    return {"campaign": campaign_no, "e_target": e, "rows": rows}


