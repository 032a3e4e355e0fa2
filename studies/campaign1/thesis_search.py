"""The search for the compaction's rolling resistance mu_r,c that brings the thesis-way box
specimen (studies.campaign1.thesis_specimen) to p' = 100 kPa in its central 9 mm cube, and the
specimen file it makes.

    /usr/bin/python3 -m studies.campaign1.thesis_search --size quick --e 0.79 [--workers 2]
    /usr/bin/python3 -m studies.campaign1.thesis_search --size reference --e 0.75 --workers 1

Each trial is one whole preparation (pour, lid, relaxation) at one mu_r,c, run in its own
process (so that two run at once on two cores), checkpointed and resumable, and logged as
trials/<key>.json. The search brackets p'(mu_r,c) on [0, 1] and narrows it by the secant in
log p' (bisection when the secant leaves the bracket) until p' is within TOLERANCE of 100 kPa;
the trial nearest 100 kPa is the specimen. p' is what the thesis searched for, never a
cyclic result. The chosen trial's state becomes a dem-specimen file with its exact-state
sidecar: <cache>/thesis_way/c1tw_<size>_e<e>_n<n>_s<seed>.npz, its regions, wall-layer
profile and search in <same>.report.json."""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from engine_ext import state_io
from engine_ext.atomic_io import atomic_write_text

from studies import specimen as S
from studies.campaign1 import box_state
from studies.campaign1 import thesis_specimen as T
from studies.campaign1.config import CAMPAIGN as C
from studies.specimen.cache import DEFAULT_SPECIMENS

TARGET_KPA = 100.0
TOLERANCE = 0.05              # |p' - 100 kPa| / 100 kPa
MAX_TRIALS = 8
MIN_STEP = 5e-4               # mu_r,c closer than this to a trial is not tried (p' is not smooth below it)
START = (0.0,)                # the bracket's dense end; the bed jams looser as mu_r,c rises (FIRST_STEP, then doubling)
BRACKET = (0.0, 1.0)
FIRST_STEP = 0.01             # up from 0: p' rises steeply with mu_r,c there (quick: 0 -> 92, 0.0047 -> 152, 0.1 -> 524 kPa)


def folder(cache_dir, size):
    return Path(cache_dir or DEFAULT_SPECIMENS) / "thesis_way" / size


def specimen_file(cache_dir, rc):
    return folder(cache_dir, rc.size) / f"{rc.key()}.npz"


def trial_file(cache_dir, rc):
    return folder(cache_dir, rc.size) / "trials" / f"{rc.key()}.json"


def specimen_label(e_label, count_search_mu=None, seed=0):
    """'e0.79': the thesis's count, mu_r,c searched; 'e0.79_count_mur0': mu_r,c held at 0, the
    count searched from the thesis's count at e = 0.79; '_s1' after either: seed 1 (seed 0 is the
    default specimen and keeps the bare label)."""
    return (f"e{float(e_label):g}" + ("" if count_search_mu is None else f"_count_mur{float(count_search_mu):g}")
            + ("" if not seed else f"_s{int(seed)}"))


def index(cache_dir, size):
    """{label: {file, knob, recipe, p_cube_kPa}} of the specimens made (index.json)."""
    p = folder(cache_dir, size) / "index.json"
    return json.loads(p.read_text()) if p.is_file() else {}


def run_trial(rc, cache_dir, threads=1, quiet=False, need_state=False):
    """One preparation; writes its JSON (and final state) and returns the record. A logged trial
    is read back; with need_state, one whose state file is gone (a fresh clone keeps only the
    JSON) is run again, which gives the same state bit for bit on the same engine build."""
    out = trial_file(cache_dir, rc)
    if out.is_file() and (out.with_suffix(".state.npz").is_file() or not need_state):
        return json.loads(out.read_text())
    return prepare_trial(rc, cache_dir, threads, quiet)[1]


def prepare_trial(rc, cache_dir, threads=1, quiet=False):
    """Run one preparation (resuming its checkpoint) and log it; returns (simulation, record)."""
    out = trial_file(cache_dir, rc)
    out.parent.mkdir(parents=True, exist_ok=True)
    ck = out.with_suffix(".checkpoint.npz")
    sim, rec = T.prepare(rc, threads=threads, checkpoint=ck, quiet=quiet)
    rec["regions"] = box_state.regions(sim, T.MEASUREMENT_CUBE)
    rec["p_cube_kPa"] = rec["regions"]["cube"]["p_kPa"]
    state_io.save(out.with_suffix(".state.npz"), sim.get_state(), {"recipe": rec["recipe"]})
    atomic_write_text(out, json.dumps(rec, indent=1, default=float))
    for f in (ck, Path(str(ck) + ".json")):
        f.unlink(missing_ok=True)
    return sim, rec


def _spawn(rc, cache_dir, quiet):
    cmd = [sys.executable, "-m", "studies.campaign1.thesis_search", "--trial", "--size", rc.size, "--e", str(rc.e_label),
           "--mu-rolling-compaction", repr(rc.mu_rolling_compaction), "--wall-speed-factor", repr(rc.wall_speed_factor),
           "--seed", str(rc.seed), "--n", str(rc.n)] + (["--cache", str(cache_dir)] if cache_dir else []) \
        + (["--quiet"] if quiet else [])
    return subprocess.Popen(cmd)


def _trials(rcs, cache_dir, workers, quiet):
    """Records of the recipes, run `workers` at a time in subprocesses (cached ones read)."""
    todo = [rc for rc in rcs if not trial_file(cache_dir, rc).is_file()]
    while todo:
        batch, todo = todo[:workers], todo[workers:]
        if workers == 1 and len(batch) == 1:
            run_trial(batch[0], cache_dir, quiet=quiet)
            continue
        procs = [_spawn(rc, cache_dir, quiet) for rc in batch]
        for p, rc in zip(procs, batch):
            if p.wait() != 0:
                raise RuntimeError(f"trial {rc.key()} failed (exit {p.returncode})")
    return [json.loads(trial_file(cache_dir, rc).read_text()) for rc in rcs]


def _next_points(done, workers):
    """The next mu_r,c values: bisection of the bracket, or the secant in log p' once both of its
    ends carry load, plus a second point when two workers are free."""
    pts = sorted((d["recipe"]["mu_rolling_compaction"], d["p_cube_kPa"]) for d in done)
    below = [m for m, p in pts if p < TARGET_KPA]
    above = [m for m, p in pts if p >= TARGET_KPA]
    lo = max(below) if below else None
    hi = min([m for m in above if lo is None or m > lo], default=None)
    if lo is None:          # every trial above: the bracket's dense end, else nothing reaches it
        return [] if min(m for m, _ in pts) <= BRACKET[0] else [BRACKET[0]]
    if hi is None:          # every trial below: towards the loose end
        top = max(m for m, _ in pts)
        return [] if top >= BRACKET[1] else [min(BRACKET[1], 2.0 * top if top > 0 else FIRST_STEP)]
    plo, phi = dict(pts)[lo], dict(pts)[hi]
    m = 0.5 * (lo + hi)       # bisection while the dense end is unjammed (p' there says nothing of the slope)
    if plo > 0.1 * TARGET_KPA and phi > plo:
        ylo, yhi = math.log(plo), math.log(phi)
        m = lo + (math.log(TARGET_KPA) - ylo) * (hi - lo) / (yhi - ylo)
        if not lo < m < hi:
            m = 0.5 * (lo + hi)
    out = [m]
    if workers > 1:
        w = 0.25 * (hi - lo)
        out.append(min(hi - 0.1 * (hi - lo), m + w) if m - lo < hi - m else max(lo + 0.1 * (hi - lo), m - w))
    return out[:workers]


def search(size, e_label, seed=0, wall_speed_factor=50.0, workers=2, cache_dir=None, quiet=False, n=None,
           max_trials=MAX_TRIALS, min_step=MIN_STEP):
    """Trials until one is within TOLERANCE; returns (chosen record, all records)."""
    mk = lambda m: T.recipe(size, e_label, round(float(m), 4), wall_speed_factor, seed, n)   # noqa: E731
    done = _trials([mk(m) for m in START], cache_dir, workers, quiet)
    while True:
        best = min(done, key=lambda d: abs(d["p_cube_kPa"] - TARGET_KPA))
        if abs(best["p_cube_kPa"] - TARGET_KPA) <= TOLERANCE * TARGET_KPA or len(done) >= max_trials:
            break
        cand = _next_points(done, workers)
        pts = [m for m in cand if all(abs(m - d["recipe"]["mu_rolling_compaction"]) > min_step for d in done)]
        if not pts:
            reached = sorted((d["recipe"]["mu_rolling_compaction"], round(d["p_cube_kPa"], 2)) for d in done)
            if cand:    # the bracket holds 100 kPa, but narrower than the resolution allows
                raise T.PreparationError(
                    f"mu_rolling_compaction: the next trial, {cand[0]:.5f}, is within min_step = {min_step:g} of one "
                    f"already run, and no trial is within {100 * TOLERANCE:g} % of {TARGET_KPA:g} kPa; trials (mu_r, "
                    f"p' kPa): {reached} (p' is not monotonic at this resolution: --min-step smaller tries it, "
                    f"--max-trials {len(done)} takes the nearest)")
            raise T.PreparationError(f"mu_rolling_compaction: p' = {TARGET_KPA:g} kPa is not reachable within "
                                     f"[{BRACKET[0]:g}, {BRACKET[1]:g}]; trials (mu_r, p' kPa): {reached}")
        done += _trials([mk(m) for m in pts], cache_dir, workers, quiet)
    return best, done


def _count_at_target(rec):
    """The count that would put this trial's compaction at 100 kPa when the lid stops at L: the
    lid height H_100 where the cube passed 100 kPa (its p'-H trajectory, log-linear between
    records) scales the count by L / H_100 (the same whole-box solid fraction in the cube)."""
    tr = (rec.get("compaction") or {}).get("trajectory_H_m_p_cube_kPa") or []
    L, n = rec["recipe"]["edge_m"], rec["recipe"]["n"]
    for (H1, p1), (H2, p2) in zip(tr, tr[1:]):
        if p1 < TARGET_KPA <= p2 and p1 > 0:
            H = H1 + (math.log(TARGET_KPA) - math.log(p1)) * (H2 - H1) / (math.log(p2) - math.log(p1))
            return int(round(n * L / H))
    return None


def search_count(size, mu_rolling_compaction, e_label=0.79, seed=0, wall_speed_factor=50.0, workers=1, cache_dir=None,
                 quiet=False, n_start=None):
    """The fallback when no mu_r,c in [0, 1] reaches 100 kPa at the thesis's count: mu_r,c held,
    the count n searched (the lid's p'-H trajectory gives the first guess, then the secant in
    log p', bisection while one end is unjammed) until the cube ends within TOLERANCE of 100 kPa.
    e is then what the procedure gives at 100 kPa. Returns (chosen record, all records)."""
    mk = lambda n: T.recipe(size, e_label, mu_rolling_compaction, wall_speed_factor, seed, int(n))   # noqa: E731
    done = _trials([mk(n_start or T.thesis_count(e_label, size))], cache_dir, workers, quiet)
    while True:
        best = min(done, key=lambda d: abs(d["p_cube_kPa"] - TARGET_KPA))
        if abs(best["p_cube_kPa"] - TARGET_KPA) <= TOLERANCE * TARGET_KPA or len(done) >= MAX_TRIALS:
            return best, done
        pts = sorted((d["recipe"]["n"], d["p_cube_kPa"]) for d in done)
        below = [n for n, p in pts if p < TARGET_KPA]
        above = [n for n, p in pts if p >= TARGET_KPA]
        lo, hi = (max(below) if below else None), (min(above) if above else None)
        if lo is not None and hi is not None:
            plo, phi = dict(pts)[lo], dict(pts)[hi]
            m = 0.5 * (lo + hi)
            if plo > 0.1 * TARGET_KPA:
                m = lo + (math.log(TARGET_KPA) - math.log(plo)) * (hi - lo) / (math.log(phi) - math.log(plo))
            m = int(round(m))
            if not lo < m < hi:
                return best, done
        elif hi is not None:
            m = _count_at_target(next(d for d in done if d["recipe"]["n"] == hi)) or int(round(0.97 * hi))
            m = min(m, hi - 1)
        else:
            m = int(round(1.03 * lo))
        done += _trials([mk(m)], cache_dir, workers, quiet)


def make_specimen(size, e_label, seed=0, wall_speed_factor=50.0, workers=2, cache_dir=None, quiet=False, n=None,
                  count_search_mu=None, max_trials=MAX_TRIALS, min_step=MIN_STEP):
    """The specimen file of the chosen trial (made once); returns its path. count_search_mu: hold
    mu_r,c at this value and search the count instead (search_count)."""
    if count_search_mu is None:
        best, done = search(size, e_label, seed, wall_speed_factor, workers, cache_dir, quiet, n, max_trials, min_step)
        knob = "mu_rolling_compaction"
    else:
        best, done = search_count(size, count_search_mu, e_label, seed, wall_speed_factor, workers, cache_dir, quiet, n)
        knob = "n (mu_r,c held)"
    return keep_trial(best, done, knob, specimen_label(e_label, count_search_mu, seed), cache_dir, quiet)


def keep_trial(best, done, knob, label, cache_dir=None, quiet=False):
    """Write trial `best` (a trial record) as the specimen file under `label` in the size's
    index.json; done: the trials it was chosen from, recorded with it; knob: what was searched."""
    rc = T.Recipe(**best["recipe"])
    run_trial(rc, cache_dir, quiet=quiet, need_state=True)
    path = specimen_file(cache_dir, rc)
    st, _, _ = state_io.load(trial_file(cache_dir, rc).with_suffix(".state.npz"))
    sim = T.new_simulation(rc)
    sim.set_state(st)
    sim.material = C.material()
    sim.set_gravity((0.0, 0.0, 0.0))
    rec = dict(best, regions=box_state.regions(sim, T.MEASUREMENT_CUBE),
               search=dict(target_kPa=TARGET_KPA, tolerance=TOLERANCE, knob=knob,
                           trials=[dict(mu_rolling_compaction=d["recipe"]["mu_rolling_compaction"], n=d["recipe"]["n"],
                                        p_cube_kPa=d["p_cube_kPa"], K0_cube=d["regions"]["cube"]["K0"],
                                        bed_top_m=d["pour"]["bed_top_m"]) for d in done]),
               e_profile=box_state.e_profile(sim), campaign=1, engine_build=S.engine_fingerprint(),
               thesis_way_version=T.PROCEDURE_VERSION)
    path.parent.mkdir(parents=True, exist_ok=True)
    S.save_simulation(sim, path, C, procedure=T.PROCEDURE, parameters=rec, seed=rc.seed)
    atomic_write_text(path.with_suffix(".report.json"), json.dumps(rec, indent=1, default=float))
    idx_path = folder(cache_dir, rc.size) / "index.json"
    idx = json.loads(idx_path.read_text()) if idx_path.is_file() else {}
    idx[label] = dict(file=path.name, knob=rec["search"]["knob"], recipe=rec["recipe"], p_cube_kPa=rec["p_cube_kPa"])
    atomic_write_text(idx_path, json.dumps(idx, indent=1, sort_keys=True))
    r = rec["regions"]
    if not quiet:
        print(f"[thesis specimen] {path}: mu_r,c = {rc.mu_rolling_compaction:g}, e_box = {r['box']['e']:.4f}, "
              f"e_cube = {r['cube']['e']:.4f}, p'_cube = {r['cube']['p_kPa']:.2f} kPa, K0_cube = {r['cube']['K0']:.3f}, "
              f"Z_cube = {r['cube']['Z']:.3f}", flush=True)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], prog="studies.campaign1.thesis_search")
    ap.add_argument("--size", choices=sorted(T.SIZES), default="quick")
    ap.add_argument("--e", type=float, default=0.79, help="the thesis's e (0.79 or 0.75): sets the count")
    ap.add_argument("--n", type=int, default=None, help="particle count (default: the thesis's, scaled by volume)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--wall-speed-factor", type=float, default=50.0, help="lid speed / 0.2 mm/s")
    ap.add_argument("--workers", type=int, default=2, help="trials at once (one process each)")
    ap.add_argument("--cache", default=None, help=f"specimen cache (default {DEFAULT_SPECIMENS})")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--max-trials", type=int, default=MAX_TRIALS, help=f"trials before the nearest is taken "
                    f"(default {MAX_TRIALS})")
    ap.add_argument("--min-step", type=float, default=MIN_STEP, help=f"closest mu_r,c to a trial already run that "
                    f"the search tries (default {MIN_STEP:g}), in (0, 0.1]")
    ap.add_argument("--trial", action="store_true", help="run one trial (--mu-rolling-compaction) and exit")
    ap.add_argument("--mu-rolling-compaction", type=float, default=None)
    ap.add_argument("--keep", action="store_true", help="with --trial: write the trial as a specimen file, labelled "
                    "by e and seed in index.json (another realisation of a recipe, e.g. seeds 1 and 2)")
    ap.add_argument("--count-search-mu", type=float, default=None, help="hold mu_r,c at this value and search the "
                    "count for 100 kPa instead (when no mu_r,c in [0, 1] reaches it at the thesis's count)")
    a = ap.parse_args(argv)
    try:
        if a.keep and not a.trial:
            raise T.PreparationError("keep: allowed only with --trial (a search keeps its own choice)")
        if a.trial:
            rc = T.recipe(a.size, a.e, a.mu_rolling_compaction, a.wall_speed_factor, a.seed, a.n)
            rec = run_trial(rc, a.cache, quiet=a.quiet)
            print(f"[trial {rc.key()}] p'_cube = {rec['p_cube_kPa']:.3f} kPa", flush=True)
            if a.keep:     # another realisation of a recipe, not a search: its knob says so
                keep_trial(rec, [rec], f"none (mu_r,c held at {rc.mu_rolling_compaction:g}, seed {rc.seed})",
                           specimen_label(a.e, None, rc.seed), a.cache, a.quiet)
            return 0
        if a.workers < 1:
            raise T.PreparationError(f"workers = {a.workers}: allowed >= 1")
        if not 0 < a.min_step <= 0.1:
            raise T.PreparationError(f"min_step = {a.min_step:g}: allowed (0, 0.1]")
        make_specimen(a.size, a.e, a.seed, a.wall_speed_factor, a.workers, a.cache, a.quiet, a.n, a.count_search_mu,
                      a.max_trials, a.min_step)
        return 0
    except T.PreparationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
