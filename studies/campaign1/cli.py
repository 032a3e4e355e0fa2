"""Campaign 1's command line, the same in every entry mode: /usr/bin/python3 studies/sh.py
(love.py, rayleigh.py), yade [-n -x] studies/rayleigh.py, and yade-batch with a table
(studies/tables/campaign1.table), whose row gives the options. Refused options exit with
status 2 and a one-line message naming the parameter and the allowed range."""
from __future__ import annotations

import argparse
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
from studies.core.yade_host import entry, in_batch, in_yade, read_table_row, wait_if_batch


def build_parser(family=None):
    prog = {"sh": "studies/sh.py", "love": "studies/love.py", "rayleigh": "studies/rayleigh.py"}.get(family,
                                                                                                   "campaign1")
    ap = argparse.ArgumentParser(prog=prog, description="Campaign 1: liquefaction under SH-, Love- and "
                                 "Rayleigh-wave strain paths (thesis ch. 4). Quick mode by default.")
    m = ap.add_mutually_exclusive_group()
    m.add_argument("--quick", dest="mode", action="store_const", const="quick", help="small specimen, scaled "
                   "frequency (default)")
    m.add_argument("--reference", dest="mode", action="store_const", const="reference",
                   help="thesis specimen size (16,672 / 17,053 particles), 5 Hz, output every 0.002 s")
    ap.set_defaults(mode="quick")
    ap.add_argument("--paths", nargs="+", metavar="NAME", help="any of " + ", ".join(PATH_KEYS))
    if family in (None, "rayleigh"):
        ap.add_argument("--rsn", nargs="+", type=float, metavar="RSN", help="Rayleigh paths by RSN "
                        "(default for rayleigh.py: 0 0.25 1 4, and SHV at the same e, the reference of RNDE)")
    if family in (None, "love"):
        ap.add_argument("--ar", nargs="+", type=float, metavar="AR", help="Love paths by AR (default 0.25 1 4)")
    ap.add_argument("--e", nargs="+", type=float, default=[0.79], metavar="E",
                    help="void ratios (default 0.79; as the thesis gives them, see --e-basis): each selects the "
                         "campaign-1 specimen at its e (within 0.005; results/specimens/quick/c1_e<e>_n<N>_s<seed>.npz "
                         "or thesis/c1_e<e>_n<N>.npz, made on first use by studies.specimen); with --specimen or "
                         "--boundary box only labels (a warning if the file's e differs by > 0.005)")
    ap.add_argument("--frequency", type=float, default=None, help="Hz (default: 5 in reference mode; in quick "
                    "mode the largest multiple of 10 Hz with I < 1e-3 at 100 kPa for every path)")
    ap.add_argument("--cycles", type=float, default=None, help="max number of cycles (default 50 quick, 200 "
                    "reference)")
    ap.add_argument("--out", default=None, help="output root; each path writes OUT/<path>_e<e>/ "
                    "(default results/campaign1/<mode>)")
    ap.add_argument("--seed", type=int, default=SPECIMEN_SEED, help=f"specimen seed (default {SPECIMEN_SEED})")
    ap.add_argument("--report", action="store_true", help="only (re)write the campaign's report of the runs under "
                    "OUT (campaign1_report.md/.json, figures, report.html; studies.campaign1.report) and print its "
                    "findings")
    ap.add_argument("--threads", type=int, default=1, help="engine OpenMP threads (default 1)")
    ap.add_argument("--n", type=int, default=None, help="particles of the target-e specimen (default 2000 quick; "
                    "reference: 16672 at e = 0.79, 17053 at e = 0.75)")
    ap.add_argument("--specimen", default=None, help="run this dem-specimen file (any e) instead of the target-e "
                    "specimen; its exact engine state is used when its sidecar is there")
    ap.add_argument("--boundary", choices=BOUNDARIES, default=None,
                    help="periodic: the periodic cell (the quick default); thesis_way: the thesis's box of six "
                         "frictionless walls that deform with the path, on the thesis-way specimen of the mode's size "
                         "(studies.campaign1.thesis_search; the reference default, results/campaign1_box/README.md); "
                         "box: that box on this project's isotropically compacted box specimen; both box "
                         "boundaries add the wall, cube and delivered-strain columns (OUT/<path>_e<e>_<boundary>/)")
    ap.add_argument("--e-basis", choices=E_BASES, default="thesis_box",
                    help="what --e means for a periodic specimen: thesis_box (default) = the thesis's e, a whole-box "
                         "value of its 25 d box of six walls, loose wall layers included; the specimen is made at "
                         "that box's interior e (0.720 for e = 0.79, 0.683 for 0.75: the wall layer measured on this "
                         "project's box specimen, results/campaign1_fidelity/README.md); outputs OUT/<path>_e<e>_"
                         "thesisbox/. specimen = the periodic specimen's own e (OUT/<path>_e<e>/)")
    ap.add_argument("--preparation", choices=PREPARATIONS, default="k0_search",
                    help="the periodic specimen's preparation: k0_search (default: K0 compaction at I = 1e-3 with "
                         "local damping 0.2, compaction friction searched for e) or slow (the same search with "
                         "every stage at I = 1e-4 and no local damping; OUT/<path>_e<e>_slow/)")
    ap.add_argument("--cache", default=None, help="specimen folder (default results/specimens): specimens in "
                    "DIR/quick, DIR/reference; another folder also keeps the search trials (DIR/trials, "
                    "DIR/states)")
    ap.add_argument("--outputs-per-cycle", type=float, default=None, help="quick mode (default 48)")
    ap.add_argument("--output-interval", type=float, default=None, help="seconds (reference default 0.002)")
    ap.add_argument("--ramp-cycles", type=float, default=RAMP_CYCLES, help="amplitude ramp (default 10)")
    ap.add_argument("--gamma-sh", type=float, default=GAMMA_SH, help="SH shear amplitude setting the equal-"
                    "eps*_eqv amplitudes (default 0.01)")
    ap.add_argument("--liquefaction-kPa", type=float, default=LIQUEFACTION_P_PA / 1e3,
                    help="stop when p' falls below this (default 1e-3 kPa)")
    ap.add_argument("--max-time", type=float, default=None, help="max simulated time (s)")
    ap.add_argument("--max-wall", type=float, default=None, help="wall-clock limit (s) per path; stops with a "
                    "checkpoint, a rerun resumes")
    ap.add_argument("--checkpoint-every", type=float, default=None, help="cycles between checkpoints (default 2)")
    r = ap.add_mutually_exclusive_group()
    r.add_argument("--resume", action="store_true", help="require a checkpoint and resume from it (a "
                   "checkpoint in OUT is used automatically anyway)")
    r.add_argument("--fresh", action="store_true", help="ignore and replace an existing checkpoint")
    ap.add_argument("--energy", action="store_true", help="keep the engine's energy bookkeeping (contact dissipation "
                    "in summary.json energy_J; always on for a specimen of six walls); the motion is the same, the "
                    "pair loop slower")
    ap.add_argument("--jobs", type=int, default=0, help="paths run at once, one process each (default 0: one "
                    "per core, up to the number of paths; 1 in a yade-batch row). The runs are the same bit for bit")
    ap.add_argument("--only", default=None, help=argparse.SUPPRESS)   # one path of a --jobs run (its child)
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    return ap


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
            cfgs.append(run_config(
                k, e, args.mode, frequency_hz=args.frequency, cycles=args.cycles, n=args.n, seed=args.seed,
                threads=args.threads, gamma_sh=args.gamma_sh, ramp_cycles=args.ramp_cycles,
                liquefaction_p_Pa=args.liquefaction_kPa * 1e3, outputs_per_cycle=args.outputs_per_cycle,
                output_interval_s=args.output_interval, checkpoint_every=args.checkpoint_every,
                max_time_s=args.max_time, max_wall_s=args.max_wall, cache_dir=args.cache, specimen=args.specimen,
                boundary=args.boundary, preparation=args.preparation, e_basis=args.e_basis, energy=args.energy))
    return cfgs


configs_of = configs_from_args    # the name every study CLI gives it (studies.cluster.slurm checks table rows so)


# the columns a yade-batch table may give, with their defaults (0 or '' keeps the mode's default)
TABLE_DEFAULTS = dict(path="", e=0.79, mode="quick", cycles=0.0, frequency=0.0, out="", seed=SPECIMEN_SEED, threads=1,
                      n=0, ramp_cycles=RAMP_CYCLES, max_wall=0.0, cache="", specimen="", boundary="",
                      preparation="k0_search", e_basis="", energy=0, output_interval=0.0)


def _yade_table_argv():
    """Parameters of a yade-batch job (yade.params.table) as CLI options; None outside a batch
    (the script's own command line is used)."""
    table = read_table_row(TABLE_DEFAULTS)
    return None if table is None else table_argv(table)


def table_argv(table):
    """A table row (attributes named as TABLE_DEFAULTS) as the script's options."""
    argv = ["--" + table.mode, "--e", repr(float(table.e)), "--seed", str(int(table.seed)),
            "--threads", str(int(table.threads)), "--ramp-cycles", repr(float(table.ramp_cycles))]
    # optional columns: 0 or '' keeps the mode's default
    for column, option, kind in (("path", "--paths", str), ("cycles", "--cycles", float),
                                 ("frequency", "--frequency", float), ("out", "--out", str), ("n", "--n", int),
                                 ("max_wall", "--max-wall", float), ("cache", "--cache", str),
                                 ("specimen", "--specimen", str), ("boundary", "--boundary", str),
                                 ("preparation", "--preparation", str), ("e_basis", "--e-basis", str),
                                 ("output_interval", "--output-interval", float)):
        value = getattr(table, column)
        if value:
            argv += [option, repr(float(value)) if kind is float else str(kind(value))]
    if int(getattr(table, "energy", 0) or 0):
        argv.append("--energy")
    return argv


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
            t = _yade_table_argv()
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


