"""The search for the compaction-friction knob that gives the target void ratio (safeguarded
secant / regula falsi on the end-of-consolidation e, every trial from the same cached cloud),
the trial logs that make a repeated search free, and make_specimen, which runs it."""
from __future__ import annotations

import dataclasses
import json
import math
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from engine_ext import state_io
from engine_ext.atomic_io import atomic_write_text

from studies.core.parameters import Campaign, campaign
from studies.specimen.cache import SpecimenCache
from studies.specimen.procedure import (DEFAULT_PROCEDURE, KNOB_MAX, MU_R_MAX, PROCEDURE, PROCEDURE_VERSION,
                                        Procedure, cache_key, check_size, engine_fingerprint, engine_options,
                                        make_cloud, run_trial, sim_from_state, trial_state_name)

PRIOR_KNOB_E = {
    (1, False): [(0.0, 0.566), (0.5, 0.686), (1.0, 0.725), (1.387, 0.788), (1.592, 0.811), (2.0, 0.817)],
}


REFUSE_MARGIN = 0.02   # a target this far outside the prior range is refused without a run


class TargetUnreachable(ValueError):
    """The requested void ratio lies outside what the compaction-friction knob reaches."""


class SearchFailed(RuntimeError):
    """No trial landed within the tolerance in the allowed number of trials."""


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
                prior: Sequence[Tuple[float, float]], tol: float = 0.005, max_trials: int = 8) -> Tuple[float, dict]:
    """Find k with |e(k) - e_target| <= tol. `known`: knob -> trial record already made, a memo
    only: the search visits the same knobs whatever it holds (so the specimen found depends on
    the target and the prior alone), taking a visited knob's record from it instead of running
    it again (not counted against max_trials). Raises TargetUnreachable / SearchFailed."""
    res: Dict[float, dict] = {}          # the knobs this search has visited

    def ev(k: float) -> dict:
        k = round(min(max(k, 0.0), KNOB_MAX), 4)
        if k not in res:
            res[k] = known[k] if k in known else evaluate(k)
        return res[k]

    def best():
        ok = [(abs(r["e"] - e_target), k) for k, r in res.items() if r.get("converged")]
        return min(ok) if ok else (math.inf, None)

    ks, es = _curve(prior)
    k = _invert(ks, es, e_target)
    runs = 0
    while runs < max_trials:
        if round(k, 4) not in res and round(k, 4) not in known:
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


def load_trial_log(cache: SpecimenCache, key: str) -> dict:
    p = cache.trial_log(key)
    if p.is_file():
        try:
            return json.loads(p.read_text())
        except (OSError, ValueError):
            pass
    return {"key": key, "trials": []}


def _save_trial_log(cache: SpecimenCache, key: str, log: dict) -> None:
    atomic_write_text(cache.trial_log(key), json.dumps(log, indent=1, sort_keys=True))


def prior_points(camp: Campaign) -> Tuple[List[Tuple[float, float]], bool]:
    """(knob, e) first guesses: the built-in table of this campaign/grading, else campaign 1's;
    and whether these are this campaign's own measurements. Never the trials of other searches
    in the cache: a specimen must depend on its key alone (campaign, procedure, n, seed, grading,
    engine build), not on what else the cache happens to hold. (Until procedure version 2 the
    first guesses came from every logged trial; three quick specimens of one seed then came out
    at e = 0.7912, 0.7927 and 0.7929.)"""
    table = PRIOR_KNOB_E.get((camp.campaign, camp.poly))
    own = table is not None
    return list(table if own else PRIOR_KNOB_E[(1, False)]), own


def make_specimen(campaign_no: int, e_target: float, n: int = 2000, seed: int = 0, threads: int = 1,
                  poly: bool = False, tol: float = 0.005, max_trials: int = 8, proc: Procedure = DEFAULT_PROCEDURE,
                  quiet: bool = True, cache: Optional[SpecimenCache] = None, store: bool = True):
    """A K0-consolidated specimen with |e - e_target| <= tol. Returns (sim, info) where info
    holds the chosen trial, all trials of this cloud, the campaign and the timing. The cloud
    and the trials are read from and kept in `cache` (default SpecimenCache.default()) unless
    store is False."""
    cache = cache or SpecimenCache.default()
    camp = campaign(campaign_no, poly)
    if not (isinstance(n, (int, np.integer)) and n >= 8):
        raise ValueError(f"n: must be an integer >= 8, found {n!r}")
    if not (math.isfinite(e_target) and e_target > 0):
        raise ValueError(f"e: must be finite and > 0, found {e_target!r}")
    if not (0 < tol < 0.1):
        raise ValueError(f"tol: must be in (0, 0.1), found {tol!r}")
    check_size(camp, n, seed, proc)
    key = cache_key(camp, n, seed, proc)
    prior, own_prior = prior_points(camp)
    log = load_trial_log(cache, key) if store else {"key": key, "trials": []}
    log.update(key=key, procedure=PROCEDURE, procedure_version=PROCEDURE_VERSION, campaign=dataclasses.asdict(camp),
               procedure_parameters=dataclasses.asdict(proc), n=int(n), seed=int(seed), engine=engine_fingerprint())
    known = {round(t["knob"], 4): t for t in log["trials"]
             if not store or cache.trial_state(key, trial_state_name(t["knob"])).is_file()}
    if own_prior:  # campaign 1's table is only a first guess for the others, not a reason to refuse
        _quick_refusal(camp, e_target, prior + [(t["knob"], t["e"]) for t in known.values()])
    t0 = time.perf_counter()
    cloud_box: Dict[str, Any] = {}

    def get_cloud():
        if "c" not in cloud_box:
            cloud_box["c"] = make_cloud(camp, n, seed, cache, proc, threads, quiet=quiet, store=store)
        return cloud_box["c"]

    live: Dict[float, Any] = {}
    new_trials: List[dict] = []

    def evaluate(k: float) -> dict:
        sim, rec = run_trial(camp, get_cloud(), k, proc, threads, quiet=quiet)
        new_trials.append(rec)
        if store:
            state_io.save(cache.trial_state(key, trial_state_name(k)), sim.get_state(),
                          {"what": "trial end state", "key": key, "knob": k})
            log["trials"] = [t for t in log["trials"] if round(t["knob"], 4) != round(k, 4)] + [rec]
            _save_trial_log(cache, key, log)
        live.clear()
        live[round(k, 4)] = sim
        return rec

    k, rec = search_knob(e_target, evaluate, known, prior, tol=tol, max_trials=max_trials)
    if round(k, 4) in live:
        sim = live[round(k, 4)]
    else:
        state, _, _ = state_io.load(cache.trial_state(key, trial_state_name(k)))
        sim = sim_from_state(get_cloud(), state, camp.material(), engine_options(0.0, threads), proc)
    trials = sorted(log["trials"] if store else [rec], key=lambda t: t["knob"])
    info = {"campaign": camp, "e_target": float(e_target), "tol": float(tol), "n": int(n), "seed": int(seed),
            "threads": int(threads), "key": key, "chosen": rec, "trials": trials, "new_trials": new_trials,
            "cloud_cached": bool(cloud_box.get("c", {}).get("cached", True)),
            "search_wall_time_s": time.perf_counter() - t0, "procedure": proc}
    return sim, info
