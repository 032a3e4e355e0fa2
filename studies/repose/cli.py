"""The command line of studies/angle_of_repose.py, the same from /usr/bin/python3, from
yade [-n -x] and under yade-batch (studies/tables/angle_of_repose.table: a row gives the
options). Refused options exit with status 2 and a one-line message naming the parameter and
the allowed range."""
from __future__ import annotations

import argparse
from pathlib import Path

from studies import REPO_ROOT as ROOT
from studies.core import runner
from studies.core.yade_host import entry, read_table_row, script_argv, wait_if_batch
from studies.repose import report
from studies.repose.config import SWEEP_MU_ROLLING, THESIS_ANGLE_DEG, run_config
from studies.repose.run import run_scene


def build_parser():
    ap = argparse.ArgumentParser(prog="studies/angle_of_repose.py", description=(
        "Angle of repose (thesis 4.3.1): a filled cylinder lifted at 5 mm/s off a base plate under gravity; "
        "the heap's angle from 30 radial bins. Quick mode by default."))
    m = ap.add_mutually_exclusive_group()
    m.add_argument("--quick", dest="mode", action="store_const", const="quick",
                   help="cylinder D = 13.5 d, 3300 particles, stiffness number E/(rho g d) = 5000 (default)")
    m.add_argument("--reference", dest="mode", action="store_const", const="reference",
                   help="the thesis's scene: D = 27 d, H = 82.5 d filled, the campaign's own E (batch runs: days)")
    ap.set_defaults(mode="quick")
    ap.add_argument("--campaign", type=int, default=1, help="particles of campaign 1 (d = 0.4 mm), 2 "
                    "(d = 1.8 mm) or 3 (Toyoura x10, polydisperse); default 1")
    ap.add_argument("--mu-rolling", type=float, default=None, help="rolling friction mu_r in [0, 1] (default: "
                    "the campaign's, 0.35 or 0.3)")
    ap.add_argument("--mu", type=float, default=None, help="sliding friction in (0, 2] (default 0.5)")
    ap.add_argument("--seed", type=int, default=0, help="fill seed (default 0)")
    ap.add_argument("--n", type=int, default=None, help="particles (default: the mode's)")
    ap.add_argument("--cylinder-ratio", type=float, default=None, help="cylinder diameter / d (quick 13.5, "
                    "thesis 27)")
    ap.add_argument("--stiffness-number", type=float, default=None, help="E / (rho g d) (quick 5000; the "
                    "thesis's particles: 9.6e5 campaign 1, 2.1e6 campaigns 2-3)")
    ap.add_argument("--lift-speed", type=float, default=5e-3, help="m/s (default 0.005, the thesis's)")
    ap.add_argument("--drop-gravity-fraction", type=float, default=0.1, help="the loose fill is dropped under "
                    "this fraction of g, then settled under g (default 0.1; 1: dropped under g)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--max-wall", type=float, default=None, help="wall-clock limit (s): stops with a checkpoint, "
                    "a rerun resumes")
    ap.add_argument("--out", default=None, help="output root; a run writes OUT/<label>/ (default "
                    "results/angle_of_repose/<mode>)")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--calibrate", action="store_true", help="the mu_r giving --target-deg, by bisection on the "
                   "sweep in OUT (runs the sweep points that are missing)")
    g.add_argument("--report", action="store_true", help="only tabulate the runs in OUT: sweep.csv, "
                   "angle_vs_mu_rolling.png, README.md with the thesis table")
    ap.add_argument("--target-deg", type=float, default=None, help="target angle for --calibrate (default: the "
                    "thesis's for the campaign, 30.9 for campaign 1)")
    ap.add_argument("--sweep", type=float, nargs="+", default=list(SWEEP_MU_ROLLING), help="mu_r values of the "
                    "calibration sweep (default " + " ".join(f"{v:g}" for v in SWEEP_MU_ROLLING) + ")")
    runner.add_run_options(ap)
    return ap


# the columns a yade-batch table may give, with their defaults (0 or '' keeps the default)
TABLE_DEFAULTS = dict(campaign=1, mu_rolling=-1.0, seed=0, mode="quick", out="", cylinder_ratio=0.0,
                      stiffness_number=0.0, n=0, max_wall=0.0, threads=1, drop_gravity_fraction=0.0)


def _yade_table_argv():
    """A yade-batch row's columns as options; None outside a batch."""
    table = read_table_row(TABLE_DEFAULTS)
    return None if table is None else table_argv(table)


def table_argv(table):
    """A table row (attributes named as TABLE_DEFAULTS) as the script's options."""
    argv = ["--" + table.mode, "--campaign", str(int(table.campaign)), "--seed", str(int(table.seed)),
            "--threads", str(int(table.threads))]
    if float(table.mu_rolling) >= 0:
        argv += ["--mu-rolling", repr(float(table.mu_rolling))]
    for column, option, kind in (("out", "--out", str), ("cylinder_ratio", "--cylinder-ratio", float),
                                 ("stiffness_number", "--stiffness-number", float), ("n", "--n", int),
                                 ("max_wall", "--max-wall", float),
                                 ("drop_gravity_fraction", "--drop-gravity-fraction", float)):
        value = getattr(table, column)
        if value:
            argv += [option, repr(float(value)) if kind is float else str(kind(value))]
    return argv


def _cfg_for(a, mu_rolling, seed=None):
    return run_config(campaign=a.campaign, mode=a.mode, mu=a.mu, mu_rolling=mu_rolling, seed=a.seed if seed is None
                      else seed, n=a.n, cylinder_ratio=a.cylinder_ratio, stiffness_number=a.stiffness_number,
                      lift_speed_m_per_s=a.lift_speed, drop_gravity_fraction=a.drop_gravity_fraction,
                      threads=a.threads, max_wall_s=a.max_wall)


def configs_of(a):
    """The validated configurations the options would run (none for --report)."""
    if a.report:
        return []
    return [_cfg_for(a, v) for v in a.sweep] if a.calibrate else [_cfg_for(a, a.mu_rolling)]


def main(argv=None):
    a = build_parser().parse_args(script_argv(argv, _yade_table_argv))
    out = Path(a.out) if a.out else ROOT / "results" / "angle_of_repose" / a.mode
    resume = runner.resume_mode(a)

    def cfg_for(mu_rolling, seed=a.seed):
        return _cfg_for(a, mu_rolling, seed)

    result = None
    if a.report:
        result = report.write_report(out, quiet=a.quiet)
    elif a.calibrate:
        target = THESIS_ANGLE_DEG.get(a.campaign) if a.target_deg is None else a.target_deg
        cfgs = [cfg_for(v) for v in a.sweep]        # refuses bad options before any run
        result = report.calibrate(out, cfgs, target, run=lambda c: run_scene(c, out, resume=resume,
                                  figures=not a.no_figures, quiet=a.quiet), quiet=a.quiet)
    else:
        cfg = cfg_for(a.mu_rolling)
        result = run_scene(cfg, out, resume=resume, figures=not a.no_figures, quiet=a.quiet)
        if not a.quiet and result.get("angle_deg") is not None:
            print(f"[{cfg['label']}] angle of repose {result['angle_deg']:.2f} deg +- "
                  f"{result['angle_fit_error_deg']:.2f} (fit), azimuthal spread "
                  f"{result['angle_azimuthal_spread_deg']:.2f} deg; thesis {cfg['thesis_angle_deg']} deg; "
                  f"KE/peak {result['kinetic_energy_ratio_at_measure']:.1e}; wall {result['wall_time_s']:.0f} s; "
                  f"outputs in {out / cfg['label']}", flush=True)
    wait_if_batch()
    return result


def run_script():
    entry(main)
