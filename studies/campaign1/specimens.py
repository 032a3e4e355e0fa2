"""The specimen a campaign-1 run starts from, and the engine simulation of its cyclic stage.

A target-e specimen (K0-consolidated to p' = 100 kPa at the requested void ratio, within
0.005) is looked up in a SpecimenCache and made there on first use (studies.specimen); a
--specimen FILE is used as given. The cyclic stage starts from the specimen's exact engine
state (its sidecar) or, for a file without one, from its contact table
(studies.specimen.history)."""
from __future__ import annotations

import dataclasses
import time
import warnings
from pathlib import Path

import numpy as np

import engine_ext as ee

from studies import specimen as S
from studies.campaign1.config import CAMPAIGN, E_TOLERANCE, QUICK, REFERENCE_N, SPECIMEN_SEED, STEPS_PER_CYCLE_N
from studies.core.filelock import FileLock, lock_path
from studies.core.runner import log
from studies.specimen import format as specimen_format
from studies.specimen.cache import SpecimenCache
from studies.specimen.history import state_with_history


def specimen_void_ratio(spec):
    return float(spec.summary()["void_ratio"])


def target_specimen_file(cache: SpecimenCache, mode, e, n, seed, preparation="k0_search"):
    """Where the target-e specimen lives. Quick mode: <cache>/quick/c1_e<e:.3f>_n<N>_s<seed>.npz
    (with the default cache the file of studies.specimen.quick_specimen(1, e, n, seed)).
    Reference mode: <cache>/thesis/c1_e<e:g>_n<N>.npz (seed 0; _s<seed> appended otherwise),
    the names of the thesis-size specimens in results/specimens/README.md. Another preparation
    than the default appends _<preparation> to the name."""
    if mode == "quick":
        p = cache.quick_path(1, e, n, seed)
    else:
        tail = "" if int(seed) == 0 else f"_s{int(seed)}"
        p = cache.specimens / "thesis" / f"c1_e{float(e):g}_n{int(n)}{tail}.npz"
    return p if preparation == "k0_search" else p.with_name(f"{p.stem}_{preparation}{p.suffix}")


def check_target_specimen(path, e, n, seed=None, preparation="k0_search"):
    """(Specimen, exact engine state, None) if `path` is a usable campaign-1 specimen at e
    (|e_specimen - e| <= 0.005, n particles, the seed if given, made by the current procedure
    version and the current engine_ext build, with a verified engine-state sidecar);
    (None, None, reason) if not."""
    p = Path(path)
    if not p.is_file():
        return None, None, "not made yet"
    try:
        spec = specimen_format.load_specimen(str(p))
    except specimen_format.SpecimenFileError as exc:
        return None, None, f"unreadable ({exc})"
    prov = spec.provenance or {}
    prm = prov.get("parameters") or {}
    if prm.get("procedure_version") != S.PROCEDURE_VERSION or int(prm.get("campaign", 0)) != 1 or prm.get("poly"):
        return None, None, (f"made by another procedure (campaign {prm.get('campaign')}, version "
                            f"{prm.get('procedure_version')}, current {S.PROCEDURE_VERSION})")
    want = dataclasses.asdict(S.preparation_procedure(preparation))
    if prm.get("procedure_parameters") != want:
        return None, None, f"prepared otherwise than the '{preparation}' preparation ({prm.get('procedure_parameters')})"
    if prm.get("engine_build") != S.engine_fingerprint():
        return None, None, (f"made by another engine build ({prm.get('engine_build')}; current "
                            f"{S.engine_fingerprint()})")
    if len(spec.radii_m) != int(n):
        return None, None, f"{len(spec.radii_m)} particles, not {n}"
    if seed is not None and prov.get("seed") != int(seed):
        return None, None, f"seed {prov.get('seed')}, not {seed}"
    e_spec = specimen_void_ratio(spec)
    if abs(e_spec - float(e)) > E_TOLERANCE:
        return None, None, f"e = {e_spec:.4f} is not within {E_TOLERANCE} of {float(e):g}"
    try:
        state = S.exact_state(p, spec)
    except S.EngineStateError as exc:
        return None, None, f"engine-state sidecar unusable ({exc})"
    return spec, state, None


def _lock_path(p):
    return lock_path(p, "campaign1_specimen")


def target_specimen(e, mode="quick", n=None, seed=SPECIMEN_SEED, cache=None, threads=1, quiet=False,
                    preparation="k0_search"):
    """(path, Specimen, exact engine state) of the campaign-1 specimen at void ratio e (within 0.005)
    in `cache` (a SpecimenCache; default SpecimenCache.default()): reused when
    check_target_specimen accepts it, otherwise made (studies.specimen.build: K0 compaction
    with the compaction friction searched for e, hold at the study friction; its trials in the
    same cache) and saved with its sidecar. Quick mode: 2000 particles; reference mode: the
    thesis's size (16,672 at e = 0.79, 17,053 at e = 0.75). Builds are serialised by a lock
    file, since yade-batch starts jobs at once; a target outside the reachable range raises
    studies.specimen.TargetUnreachable (a ValueError with the measured range)."""
    cache = cache or SpecimenCache.default()
    if n is None:
        n = QUICK["n_particles"] if mode == "quick" else REFERENCE_N[min(REFERENCE_N, key=lambda x: abs(x - e))]
    p = target_specimen_file(cache, mode, e, n, seed, preparation)
    spec, state, why = check_target_specimen(p, e, n, seed, preparation)
    if spec is not None:
        return p, spec, state
    p.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(_lock_path(p)):
        spec, state, why = check_target_specimen(p, e, n, seed, preparation)   # another job may have made it
        if spec is not None:
            return p, spec, state
        log(f"[specimen] {p}: {why}; making a {n}-particle campaign-1 specimen at e = {float(e):g} "
            f"(seed {seed}, studies.specimen, preparation {preparation})", quiet)
        t0 = time.perf_counter()
        S.build(1, float(e), int(n), p, report=str(p.with_suffix(".report.json")), seed=int(seed),
                threads=int(threads), quiet=quiet, cache=cache, proc=S.preparation_procedure(preparation))
        spec, state, why = check_target_specimen(p, e, n, seed, preparation)
        if spec is None:
            raise RuntimeError(f"{p}: the specimen just made is not usable: {why}")
        log(f"[specimen] saved {p}: e = {specimen_void_ratio(spec):.4f} ({time.perf_counter() - t0:.0f} s)", quiet)
        return p, spec, state


def run_specimen(cfg, quiet=False):
    """(Specimen, exact engine state or None, path) of a run configuration: --specimen FILE
    with its exact state when its sidecar belongs to it (else None: the history is taken from
    the file, with a warning when a sidecar is recorded but unusable), otherwise the target-e
    specimen of cfg's cache."""
    if cfg["specimen"]:
        p = Path(cfg["specimen"])
        spec = specimen_format.load_specimen(str(p))
        state = None
        if (spec.provenance or {}).get("engine_state"):
            try:
                state = S.exact_state(p, spec)
            except S.EngineStateError as exc:
                warnings.warn(f"{exc}; contact history taken from the specimen file")
        return spec, state, p
    if cfg.get("boundary", "periodic") == "thesis_way":
        return thesis_way_specimen(cfg)
    if cfg.get("boundary", "periodic") == "box":
        from studies.campaign1.box import box_specimen
        p, spec, state = box_specimen(cfg["n_particles"], cfg["seed"], SpecimenCache.at(cfg["cache_dir"]),
                                      cfg["threads"], quiet)
        return spec, state, p
    p, spec, state = target_specimen(cfg.get("e_target", cfg["e_label"]), cfg["mode"], cfg["n_particles"], cfg["seed"],
                                     SpecimenCache.at(cfg["cache_dir"]), cfg["threads"], quiet,
                                     cfg.get("preparation", "k0_search"))
    return spec, state, p


def thesis_way_specimen(cfg):
    """(Specimen, exact state, path) of the thesis-way box specimen of cfg's mode and e
    (studies.campaign1.thesis_search's index); a ValueError naming the command that makes it
    when there is none yet (a reference one takes about an hour a trial)."""
    from studies import specimen as S
    from studies.campaign1 import thesis_search
    label = thesis_search.specimen_label(cfg["e_label"])
    idx = thesis_search.index(cfg["cache_dir"], cfg["mode"])
    if label not in idx:
        raise ValueError(f"boundary = 'thesis_way': no {cfg['mode']} thesis-way specimen at e = {cfg['e_label']:g} "
                         f"in {thesis_search.folder(cfg['cache_dir'], cfg['mode'])}; make it with /usr/bin/python3 -m "
                         f"studies.campaign1.thesis_search --size {cfg['mode']} --e {cfg['e_label']:g}, or run "
                         "--boundary periodic")
    p = thesis_search.folder(cfg["cache_dir"], cfg["mode"]) / idx[label]["file"]
    spec = specimen_format.load_specimen(str(p))
    return spec, S.exact_state(p, spec), p


def preparation_record(spec):
    """The preparation a specimen records (summary.json 'preparation'): the procedure's name and
    version and its parameters, without the search's trial list."""
    prov = spec.provenance or {}
    prm = dict(prov.get("parameters") or {})
    search = prm.pop("search", None) or {}
    prm.pop("report", None)
    chosen = search.get("chosen") if isinstance(search, dict) else None
    if chosen:
        prm["compaction_friction"] = {k: chosen.get(k) for k in ("knob", "mu_compaction", "mu_rolling_compaction")}
    return dict(name=prov.get("procedure"), seed=prov.get("seed"), parameters=prm)


def make_simulation(spec, state, threads=1, energy=False):
    """Engine simulation for the cyclic stage: the specimen (its periodicity and walls), the
    campaign-1 law, no local damping, no gravity. With the engine state: exact contact history; without it (a
    specimen from elsewhere): the specimen's contact table on the rebuilt pair list
    (studies.specimen.history). Time, step count, accumulators and energy totals start at
    zero (the path starts at t = 0)."""
    # energy: the dissipation bookkeeping (in the lane pair loop too since issue 30; the motion
    # is the same bit for bit either way, docs/performance.md)
    opt = ee.options(rolling=True, twisting=True, local_damping=0.0, threads=int(threads), energy=bool(energy))
    sim = ee.simulation(spec.positions_m, spec.radii_m, spec.cell_H_m, material=CAMPAIGN.material(), options=opt,
                        steps_per_cycle_N=STEPS_PER_CYCLE_N, periodic=tuple(spec.periodic),
                        walls=S.engine_walls(spec))
    st = dict(state if state is not None else state_with_history(sim, spec))
    st["time_s"] = 0.0
    st["step_count"] = 0
    st["acc_scalars"] = np.zeros(3)
    st["acc_strain"] = np.zeros((3, 3))
    st["acc_last_increment"] = np.zeros((3, 3))
    st["acc_last_stress_Pa"] = np.zeros((3, 3))
    st["energy_totals"] = np.zeros(6)
    sim.set_state(st)
    return sim
