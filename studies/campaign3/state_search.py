"""The walled specimens of chapters 5 and 6 in the thesis's initial state (issue 28, item 1).

The knob is the particles' sliding friction during the pour and the K0 compression
(`prep_mu`; the study's mu = 0.5 is restored before gravity is set to 0). Why this knob: it is
the one the thesis's own procedure varies (section 4.3.2 adjusts a friction during compaction
until the state is reached), it acts where the state is made (how far the grains slide into
each other while they land and while the lid compresses them), and it is bounded physically,
[0, 1]. The target is the thesis's sigma'_v0 at p' = 100 kPa in the measurement region (151.3
kPa mono, 170.2 poly, within 5 %: so K0 = (300 / sigma'_v0 - 1) / 2 as well). The knob is set
by that state alone, before any cyclic run; Z_m is then the independent check beside the
thesis's 4.3 and 4.1. E = 1e9 Pa throughout: the pour, the K0 compression and every run after.

Each trial is one cached walled specimen (studies.campaign2.specimen.walled_specimen, the file
named by its knob), so a stopped search resumes at its next untried value.

    /usr/bin/python3 -m studies.campaign3.state_search --specimen mono [--trial --prep-mu 0.5]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from engine_ext.atomic_io import atomic_write_text

from studies import REPO_ROOT
from studies import specimen as S
from studies.campaign2 import specimen as SP
from studies.campaign2.measures import centroid_distance
from studies.campaign3 import config as C3
from studies.core.runner import log

YOUNG_PA = 1e9                     # the thesis's Table 5.1, for the pour as well
KNOB_RANGE = (0.0, 1.0)            # a sliding friction coefficient
START = (0.5, 0.2)                 # the thesis's own friction, then a lower one
TOLERANCE = 0.05                   # |sigma'_v0 / thesis - 1|
MAX_TRIALS = 7
DEFAULT_CACHE = SP.DEFAULT_CACHE       # campaigns 2 and 3 use the chosen file from there as it is
OUT = REPO_ROOT / "results" / "campaigns23_state"


class StateSearchError(ValueError):
    """A knob outside its range, or a target the bracket cannot reach."""


def target_kPa(specimen):
    return float(C3.THESIS[specimen]["sigma_v0_kPa"])


def check_knob(prep_mu):
    lo, hi = KNOB_RANGE
    if not (isinstance(prep_mu, (int, float)) and math.isfinite(prep_mu) and lo <= prep_mu <= hi):
        raise StateSearchError(f"prep_mu = {prep_mu!r}: the sliding friction during deposition must be in "
                               f"[{lo:g}, {hi:g}]")
    return float(prep_mu)


def specimen_state(sim, rec):
    """The record's state plus the unstable share and D_c of the measurement region."""
    x, r = np.asarray(sim.positions_m), np.asarray(sim.radii_m)
    lo, hi = SP.cube_bounds(sim)
    m = SP.in_box(x, lo, hi)
    n = len(r)
    return dict(sigma_v0_kPa=rec["sigma_v_cube_Pa"] / 1e3, K0=rec["K0_cube"], p_kPa=rec["p_cube_Pa"] / 1e3,
                e=rec["e_global"], e_cube=rec["e_cube"], Z=rec["Z"], Zm=rec["Zm"],
                unstable_share=(rec["n0"] + rec["n1"]) / n, D_c=float(centroid_distance(sim, m, float(np.median(r)))),
                young_Pa=rec["young_Pa"], n=n, wall_time_s=rec.get("wall_time_s"))


def trial(specimen, prep_mu, mode="quick", seed=0, cache=DEFAULT_CACHE, quiet=False, n=None, inlet_drop_m=None):
    """(path, state) of one trial: the walled specimen at this knob, E = 1e9 throughout;
    inlet_drop_m: the second knob, the inlet's height above the bed (None: the column at rest)."""
    prep_mu = check_knob(prep_mu)
    cfg = C3.campaign_config(specimen, mode, seed, prep_mu=prep_mu, young_Pa=YOUNG_PA, n=n)
    path, spec, _ = SP.walled_specimen(cfg["n_particles"], cfg["width_m"], YOUNG_PA, seed, prep_mu=prep_mu, cache=cache,
                                       quiet=quiet, poly=specimen == "poly", pour_young_Pa=None,
                                       inlet_drop_m=inlet_drop_m)
    side = Path(path).with_suffix(".state.json")      # D_c needs Voro++: measured once per file
    if side.is_file():
        st = json.loads(side.read_text())
    else:
        rec = (spec.provenance or {}).get("parameters") or {}
        st = dict(specimen_state(S.load_simulation(path, threads=1), rec), prep_mu=prep_mu, specimen=specimen,
                  inlet_drop_m=inlet_drop_m)
        atomic_write_text(side, json.dumps(st, indent=1, default=float))
    return path, st


def next_knob(done, target):
    """Bisection of the bracket (secant once both of its ends are known), or a step towards the
    target from the one side reached; None if every trial is on one side at a bracket end."""
    pts = sorted((d["prep_mu"], d["sigma_v0_kPa"]) for d in done)
    below = [(m, s) for m, s in pts if s < target]
    above = [(m, s) for m, s in pts if s >= target]
    if below and above:
        # sigma'_v0 rises with prep_mu (a rougher deposit is looser and laterally softer)
        (m0, s0), (m1, s1) = max(below, key=lambda t: t[0]), min(above, key=lambda t: t[0])
        if m0 < m1 and s1 > s0:
            m = m0 + (target - s0) * (m1 - m0) / (s1 - s0)
            return m if m0 < m < m1 else 0.5 * (m0 + m1)
        return 0.5 * (m0 + m1)
    lo, hi = KNOB_RANGE
    if above:                         # every trial too high: lower the friction
        m = min(m for m, _ in above)
        return None if m <= lo else (lo if m <= 0.05 else 0.5 * m)   # halving, then the frictionless end
    m = max(m for m, _ in below)
    return None if m >= hi else min(hi, 2.0 * m if m > 0 else 0.1)


def search(specimen, mode="quick", seed=0, cache=DEFAULT_CACHE, max_trials=MAX_TRIALS, quiet=False, inlet_drop_m=None):
    """Trials of prep_mu (at one inlet height) until sigma'_v0 is within TOLERANCE of the
    thesis's; returns (best, trials)."""
    target = target_kPa(specimen)
    done = []
    for m in START:
        done.append(trial(specimen, m, mode, seed, cache, quiet, inlet_drop_m=inlet_drop_m)[1])
        if abs(done[-1]["sigma_v0_kPa"] / target - 1) <= TOLERANCE:
            break
    while True:
        best = min(done, key=lambda d: abs(d["sigma_v0_kPa"] - target))
        if abs(best["sigma_v0_kPa"] / target - 1) <= TOLERANCE or len(done) >= max_trials:
            return best, done
        m = next_knob(done, target)
        if m is None or any(abs(m - d["prep_mu"]) < 5e-3 for d in done):
            reached = sorted((d["prep_mu"], round(d["sigma_v0_kPa"], 1)) for d in done)
            raise StateSearchError(f"prep_mu: sigma'_v0 = {target:g} kPa is not reachable within "
                                   f"[{KNOB_RANGE[0]:g}, {KNOB_RANGE[1]:g}]; trials (prep_mu, sigma'_v0 kPa): {reached}")
        done.append(trial(specimen, round(m, 3), mode, seed, cache, quiet, inlet_drop_m=inlet_drop_m)[1])


def label(specimen, inlet_drop_m=None):
    """report.json's key: the specimen, and the inlet height when it is set."""
    return specimen if inlet_drop_m is None else f"{specimen}_drop{inlet_drop_m * 1e3:g}mm"


def write_report(specimen, best, done, out=OUT):
    """results/campaigns23_state/report.json: specimens[label] (issue 28's keys) and the trials."""
    out.mkdir(parents=True, exist_ok=True)
    p = out / "report.json"
    rep = json.loads(p.read_text()) if p.is_file() else {}
    thesis = C3.THESIS[specimen]
    h = best.get("inlet_drop_m")
    rep.setdefault("specimens", {})[label(specimen, h)] = dict(
        {k: best[k] for k in ("sigma_v0_kPa", "K0", "Zm", "Z", "e", "e_cube", "unstable_share", "D_c", "young_Pa", "n")},
        knob=dict(name="prep_mu (sliding friction during the pour and K0)", value=best["prep_mu"],
                  inlet_drop_m=h),
        thesis=dict(sigma_v0_kPa=thesis["sigma_v0_kPa"], Zm=thesis["Zm0"],
                    K0_implied=(300.0 / thesis["sigma_v0_kPa"] - 1) / 2),
        within_tolerance=abs(best["sigma_v0_kPa"] / thesis["sigma_v0_kPa"] - 1) <= TOLERANCE,
        trials=sorted(done, key=lambda d: d["prep_mu"]))
    rep["units"] = "kPa, compression-positive; e between the walls, e_cube in the measurement region"
    atomic_write_text(p, json.dumps(rep, indent=1, default=float))
    return p


def main(argv=None):
    ap = argparse.ArgumentParser(prog="studies.campaign3.state_search", description=__doc__.split("\n\n")[0])
    ap.add_argument("--specimen", choices=C3.SPECIMENS, default="mono")
    ap.add_argument("--mode", choices=C3.MODES, default="quick")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    ap.add_argument("--trial", action="store_true", help="make one trial (--prep-mu) and print its state")
    ap.add_argument("--prep-mu", type=float, default=None)
    ap.add_argument("--inlet-drop-mm", type=float, default=None,
                    help="the inlet's height above the bed (mm, 0-200): the grains land at sqrt(2 g h); default: "
                         "the loose column falls from rest")
    ap.add_argument("--max-trials", type=int, default=MAX_TRIALS)
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    try:
        lo, hi = (1e3 * v for v in SP.INLET_DROP_RANGE_M)
        if a.inlet_drop_mm is not None and not (math.isfinite(a.inlet_drop_mm) and lo <= a.inlet_drop_mm <= hi):
            raise StateSearchError(f"inlet_drop_mm = {a.inlet_drop_mm:g}: the inlet's height above the bed must be in "
                                   f"[{lo:g}, {hi:g}] mm")
        h = None if a.inlet_drop_mm is None else a.inlet_drop_mm / 1e3
        if a.trial:
            if a.prep_mu is None:
                raise StateSearchError("prep_mu: --trial needs --prep-mu in [0, 1]")
            path, st = trial(a.specimen, a.prep_mu, a.mode, a.seed, a.cache, a.quiet, inlet_drop_m=h)
            print(json.dumps(dict(st, file=str(path)), indent=1, default=float))
            return 0
        best, done = search(a.specimen, a.mode, a.seed, a.cache, a.max_trials, a.quiet, inlet_drop_m=h)
        log(f"[state search] {a.specimen}: prep_mu = {best['prep_mu']:g} -> sigma'_v0 {best['sigma_v0_kPa']:.1f} kPa "
            f"(thesis {target_kPa(a.specimen):g}), K0 {best['K0']:.3f}, Z_m {best['Zm']:.2f} (thesis "
            f"{C3.THESIS[a.specimen]['Zm0']:g}); {write_report(a.specimen, best, done)}", a.quiet)
        return 0
    except (StateSearchError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
