"""Campaign 1's command line, the same in every entry mode: /usr/bin/python3 studies/sh.py
(love.py, rayleigh.py), yade [-n -x] studies/rayleigh.py, and yade-batch with a table
(studies/tables/campaign1.table), whose row gives the options. Refused options exit with
status 2 and a one-line message naming the parameter and the allowed range."""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from studies import REPO_ROOT as ROOT
from studies.campaign1.config import BOUNDARIES, E_BASES, FAMILIES, PREPARATIONS, SPECIMEN_SEED, run_config
from studies.campaign1.config import CAMPAIGN as C
from studies.campaign1.outputs import update_rnde
from studies.campaign1.paths import GAMMA_SH, LIQUEFACTION_P_PA, PATH_KEYS, RAMP_CYCLES, canonical_path
from studies.campaign1.run import run_path
from studies.core import params
from studies.core.params import FRESH, RESUME, RUN_PARAMS, Param
from studies.core.yade_host import entry, in_batch, in_yade, wait_if_batch


# The one description of campaign 1's options (studies.core.params): the parser, the yade-batch
# columns with their defaults and a row's options derive from it; run_config checks the values.
PARAMS = (
    Param("mode", default="quick", switch=True, choices=("quick", "reference"), always=True, config="mode",
          choice_help=("small specimen, scaled frequency (default)",
                       "thesis specimen size (16,672 / 17,053 particles), 5 Hz, output every 0.002 s")),
    Param("paths", nargs="+", metavar="NAME", help="any of " + ", ".join(PATH_KEYS), column="path"),
    Param("rsn", float, nargs="+", metavar="RSN", table=False, help="Rayleigh paths by RSN (default for "
          "rayleigh.py: 0 0.25 1 4, and SHV at the same e, the reference of RNDE)"),
    Param("ar", float, nargs="+", metavar="AR", table=False, help="Love paths by AR (default 0.25 1 4)"),
    Param("e", float, default=[0.79], nargs="+", metavar="E", always=True,
          help="void ratios (default 0.79; as the thesis gives them, see --e-basis): each selects the "
               "campaign-1 specimen at its e (within 0.005; results/specimens/quick/c1_e<e>_n<N>_s<seed>.npz "
               "or thesis/c1_e<e>_n<N>.npz, made on first use by studies.specimen); with --specimen or "
               "--boundary box only labels (a warning if the file's e differs by > 0.005)"),
    Param("frequency", float, config="frequency_hz", help="Hz (default: 5 in reference mode; in quick "
          "mode the largest multiple of 10 Hz with I < 1e-3 at 100 kPa for every path)"),
    Param("cycles", float, config="cycles", help="max number of cycles (default 50 quick, 200 reference)"),
    Param("out", help="output root; each path writes OUT/<path>_e<e>/ (default results/campaign1/<mode>)"),
    Param("seed", int, SPECIMEN_SEED, always=True, config="seed", help=f"specimen seed (default {SPECIMEN_SEED})"),
    Param("report", bool, table=False, help="only (re)write the campaign's report of the runs under OUT "
          "(campaign1_report.md/.json, figures, report.html; studies.campaign1.report) and print its findings"),
    Param("threads", int, 1, always=True, config="threads", help="engine OpenMP threads (default 1)"),
    Param("n", int, config="n", help="particles of the target-e specimen (default 2000 quick; reference: 16672 "
          "at e = 0.79, 17053 at e = 0.75)"),
    Param("specimen", config="specimen", help="run this dem-specimen file (any e) instead of the target-e "
          "specimen; its exact engine state is used when its sidecar is there"),
    Param("boundary", choices=BOUNDARIES, config="boundary",
          help="periodic: the periodic cell (the quick default); thesis_way: the thesis's box of six "
               "frictionless walls that deform with the path, on the thesis-way specimen of the mode's size "
               "(studies.campaign1.thesis_search; the reference default, results/campaign1_box/README.md); "
               "box: that box on this project's isotropically compacted box specimen; both box "
               "boundaries add the wall, cube and delivered-strain columns (OUT/<path>_e<e>_<boundary>/)"),
    Param("e_basis", default="thesis_box", choices=E_BASES, config="e_basis",
          help="what --e means for a periodic specimen: thesis_box (default) = the thesis's e, a whole-box "
               "value of its 25 d box of six walls, loose wall layers included; the specimen is made at "
               "that box's interior e (0.720 for e = 0.79, 0.683 for 0.75: the wall layer measured on this "
               "project's box specimen, results/campaign1_fidelity/README.md); outputs OUT/<path>_e<e>_"
               "thesisbox/. specimen = the periodic specimen's own e (OUT/<path>_e<e>/)"),
    # the column's default is the parser's, so a row gives --preparation unless it is ''
    Param("preparation", default="k0_search", choices=PREPARATIONS, table_default="k0_search",
          config="preparation",
          help="the periodic specimen's preparation: k0_search (default: K0 compaction at I = 1e-3 with "
               "local damping 0.2, compaction friction searched for e) or slow (the same search with "
               "every stage at I = 1e-4 and no local damping; OUT/<path>_e<e>_slow/)"),
    Param("cache", config="cache_dir", help="specimen folder (default results/specimens): specimens in "
          "DIR/quick, DIR/reference; another folder also keeps the search trials (DIR/trials, DIR/states)"),
    Param("outputs_per_cycle", float, table=False, config="outputs_per_cycle", help="quick mode (default 48)"),
    Param("output_interval", float, config="output_interval_s", help="seconds (reference default 0.002)"),
    Param("ramp_cycles", float, RAMP_CYCLES, always=True, config="ramp_cycles", help="amplitude ramp (default 10)"),
    Param("gamma_sh", float, GAMMA_SH, table=False, config="gamma_sh", help="SH shear amplitude setting the "
          "equal-eps*_eqv amplitudes (default 0.01)"),
    Param("liquefaction_kPa", float, LIQUEFACTION_P_PA / 1e3, table=False,
          help="stop when p' falls below this (default 1e-3 kPa)"),
    Param("max_time", float, table=False, config="max_time_s", help="max simulated time (s)"),
    Param("max_wall", float, config="max_wall_s", help="wall-clock limit (s) per path; stops with a "
          "checkpoint, a rerun resumes"),
    Param("checkpoint_every", float, table=False, config="checkpoint_every",
          help="cycles between checkpoints (default 2)"),
    dataclasses.replace(RESUME, help="require a checkpoint and resume from it (a checkpoint in OUT is used "
                        "automatically anyway)"),
    FRESH,
    Param("energy", bool, config="energy", help="keep the engine's energy bookkeeping (contact dissipation in "
          "summary.json energy_J; always on for a specimen of six walls); the motion is the same, the pair "
          "loop slower"),
    Param("jobs", int, 0, table=False, help="paths run at once, one process each (default 0: one per core, up "
          "to the number of paths; 1 in a yade-batch row). The runs are the same bit for bit"),
    Param("only", help=argparse.SUPPRESS, table=False),   # one path of a --jobs run (its child)
    *RUN_PARAMS[2:],                                      # --no-figures, --quiet
)
_FAMILY_ONLY = {"rsn": "rayleigh", "ar": "love"}          # options of one entry script (and of none)
TABLE_DEFAULTS = params.table_defaults(PARAMS)            # the columns a yade-batch table may give


def build_parser(family=None):
    prog = {"sh": "studies/sh.py", "love": "studies/love.py", "rayleigh": "studies/rayleigh.py"}.get(family,
                                                                                                   "campaign1")
    ap = argparse.ArgumentParser(prog=prog, description="Campaign 1: liquefaction under SH-, Love- and "
                                 "Rayleigh-wave strain paths (thesis ch. 4). Quick mode by default.")
    return params.add_to_parser(ap, [p for p in PARAMS if family is None or _FAMILY_ONLY.get(p.name, family) == family])


def table_argv(table):
    """A table row (attributes named as TABLE_DEFAULTS) as the script's options."""
    return params.row_argv(table, PARAMS)


def resolve_paths(args, family=None):
    if getattr(args, "only", None):
        return [canonical_path(args.only)]
    names = []
    if getattr(args, "paths", None):
        names += [canonical_path(p) for p in args.paths]
    if getattr(args, "rsn", None):
        names += [canonical_path(f"Rayleigh_RSN{x:g}") for x in args.rsn]
    if getattr(args, "ar", None):
        names += [canonical_path(f"Love_AR{x:g}") for x in args.ar]
    if not names:
        names = list(FAMILIES[family]) if family else list(PATH_KEYS)
        if family == "rayleigh":
            names.append("SHV")       # RNDE = NDE / NDE of SHV at the same e: the chapter's key number
    seen = []
    for n in names:
        if n not in seen:
            seen.append(n)
    return seen


def configs_from_args(args, family=None):
    keys = resolve_paths(args, family)
    cfgs = []
    for e in args.e:
        for k in keys:
            cfgs.append(run_config(k, e, **params.config_kwargs(args, PARAMS),
                                   liquefaction_p_Pa=args.liquefaction_kPa * 1e3))
    return cfgs


configs_of = configs_from_args    # the name every study CLI gives it (studies.cluster.slurm checks table rows so)


def _yade_bridge():
    """A callable that writes the engine state into the YADE scene after each output
    (engine_ext.yade_bridge.to_yade), or None when the bridge is not importable. The first
    call fills an empty scene: periodic cell and one sphere per particle (FrictMat with the
    campaign's E, r_k as YADE's poisson, mu, rho), so the viewer and exporters see the run."""
    try:
        from engine_ext import yade_bridge
        to_yade = yade_bridge.to_yade
    except Exception:
        return None
    import builtins
    O = builtins.O
    ids = []

    body_map = []

    def push(sim):
        if not ids:
            from yade import FrictMat, Matrix3, utils
            mat = O.materials.append(FrictMat(young=C.young_Pa, poisson=C.stiffness_ratio,
                                              frictionAngle=math.atan(C.mu), density=C.density_kg_m3))
            x, r = np.asarray(sim.positions_m), np.asarray(sim.radii_m)
            ids.extend(O.bodies.append([utils.sphere(tuple(x[k]), float(r[k]), material=mat)
                                        for k in range(len(r))]))
            links = []
            if sim.n_walls:  # the box: one YADE wall per face, moved with it (to_yade)
                O.periodic = False
                for w in sim.walls():
                    a = int(w["axis"])
                    links.append((O.bodies.append(utils.wall(0.0, axis=a, sense=1 if int(w["side"]) == 0 else -1,
                                                             material=mat)), np.zeros(3)))
            else:
                O.periodic = True
                O.cell.hSize = Matrix3(*np.asarray(sim.cell_H_m).ravel())
            body_map.append(yade_bridge.BodyMap(ids, links))
        to_yade(sim, O, body_map[0])
    return push


def run_script(family):
    """Entry of studies/sh.py, love.py and rayleigh.py: refused options exit with status 2 and
    the message with the numbers."""
    entry(main, family=family)


def main(argv=None, family=None):
    yade_mode = in_yade()
    if argv is None:
        argv = sys.argv[1:]
        if yade_mode:
            t = params.batch_row_argv(PARAMS)
            if t is not None:
                argv = t
    args = build_parser(family).parse_args(argv)
    out = Path(args.out) if args.out else ROOT / "results" / "campaign1" / args.mode
    if args.report:
        return _report(out)
    cfgs = configs_from_args(args, family)     # refuses bad options before any work
    sc = cfgs[0]["frequency_scaling"]
    if sc is not None and not args.quiet:
        print(f"[campaign1] quick mode: frequency {sc['frequency_hz']:g} Hz = {sc['scale_vs_thesis']:g} x the "
              f"thesis's 5 Hz. Rule: {sc['rule']}. Limiting path {sc['limiting_path']}: f_max = "
              f"{sc['f_max_hz']:.4g} Hz; at {sc['frequency_hz']:g} Hz peak shear rate "
              f"{sc['peak_shear_rate_per_s']:.4g} 1/s, I = {sc['I_at_100kPa']:.3e} at p' = 100 kPa.", flush=True)
    bridge = _yade_bridge() if yade_mode else None
    if yade_mode and bridge is None and not args.quiet:
        print("[yade] engine_ext.yade_bridge.to_yade not available: O.bodies/O.cell are not updated", flush=True)
    resume = "always" if args.resume else ("never" if args.fresh else "auto")
    results = []
    jobs = _jobs(args, len(cfgs))
    if jobs > 1:
        _run_in_processes(argv, family, cfgs, jobs)
    else:
        for cfg in cfgs:
            results.append(run_path(cfg, out, resume=resume, figures=not args.no_figures, quiet=args.quiet,
                                    bridge=bridge))
    if args.only:
        return results
    update_rnde(out)
    if not args.quiet and not in_batch():
        _report(out)
    wait_if_batch()
    return results


def _jobs(args, n_runs):
    """Processes for the runs: --jobs, or one per core up to the runs (1 in a batch row, where
    yade-batch shares the cores, and for a single run)."""
    if args.jobs < 0:
        raise ValueError(f"jobs: must be an integer >= 0 (0: one per core), found {args.jobs}")
    if args.only or in_batch() or n_runs < 2:
        return 1
    return min(n_runs, args.jobs or len(os.sched_getaffinity(0)))


def _run_in_processes(argv, family, cfgs, jobs):
    """Each run in a child process of this script (`--only PATH --e E`), `jobs` at a time; the
    specimen they share is made once under its lock. A child's failure stops the command."""
    script = ROOT / "studies" / f"{family or 'rayleigh'}.py"
    todo = [[sys.executable, str(script), *argv, "--only", c["path"], "--e", repr(float(c["e_label"])), "--jobs", "1"]
            for c in cfgs]
    running, failed = {}, []
    while todo or running:
        while todo and len(running) < jobs:
            cmd = todo.pop(0)
            running[subprocess.Popen(cmd)] = cmd[cmd.index("--only") + 1]
        time.sleep(0.5)
        for p in [p for p in running if p.poll() is not None]:
            key = running.pop(p)
            if p.returncode != 0:
                failed.append(f"{key} (exit {p.returncode})")
    if failed:
        raise RuntimeError("paths failed: " + ", ".join(failed))


def _report(out):
    """The campaign's report of the runs under out, with its findings printed (the main command
    ends with it)."""
    from studies.campaign1 import report
    if not any(Path(out).rglob("summary.json")):
        raise ValueError(f"out: no campaign-1 runs (*/summary.json) under {out}")
    runs, rows = report.report([Path(out)], Path(out))
    report.print_findings(rows, out)
    return runs


