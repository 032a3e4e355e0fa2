"""The command line of studies/angle_of_repose.py, the same from /usr/bin/python3, from
yade [-n -x] and under yade-batch (studies/tables/angle_of_repose.table: a row gives the
options). Refused options exit with status 2 and a one-line message naming the parameter and
the allowed range."""
from __future__ import annotations

import argparse
from pathlib import Path

from studies import REPO_ROOT as ROOT
from studies.core import params, runner
from studies.core.params import RUN_PARAMS, Param
from studies.core.yade_host import entry, script_argv, wait_if_batch
from studies.repose import report
from studies.repose.config import SWEEP_MU_ROLLING, THESIS_ANGLE_DEG, run_config
from studies.repose.run import run_scene


# The one description of the scene's options (studies.core.params): the parser, the yade-batch
# columns with their defaults and a row's options derive from it; run_config checks the values.
PARAMS = (
    Param("mode", default="quick", switch=True, choices=("quick", "reference"), always=True, config="mode",
          choice_help=("cylinder D = 13.5 d, 3300 particles, stiffness number E/(rho g d) = 5000 (default)",
                       "the thesis's scene: D = 27 d, H = 82.5 d filled, the campaign's own E (batch runs: days)")),
    Param("campaign", int, 1, always=True, config="campaign", help="particles of campaign 1 (d = 0.4 mm), 2 "
          "(d = 1.8 mm) or 3 (Toyoura x10, polydisperse); default 1"),
    # -1 in a row: the campaign's own (a sweep point passes its own value, _cfg_for)
    Param("mu_rolling", float, table_default=-1.0, help="rolling friction mu_r in [0, 1] (default: the "
          "campaign's, 0.35 or 0.3)"),
    Param("mu", float, table=False, config="mu", help="sliding friction in (0, 2] (default 0.5)"),
    Param("seed", int, 0, always=True, help="fill seed (default 0)"),
    Param("n", int, config="n", help="particles (default: the mode's)"),
    Param("cylinder_ratio", float, config="cylinder_ratio", help="cylinder diameter / d (quick 13.5, thesis 27)"),
    Param("stiffness_number", float, config="stiffness_number", help="E / (rho g d) (quick 5000; the "
          "thesis's particles: 9.6e5 campaign 1, 2.1e6 campaigns 2-3)"),
    Param("lift_speed", float, 5e-3, table=False, config="lift_speed_m_per_s",
          help="m/s (default 0.005, the thesis's)"),
    Param("drop_gravity_fraction", float, 0.1, config="drop_gravity_fraction", help="the loose fill is dropped "
          "under this fraction of g, then settled under g (default 0.1; 1: dropped under g)"),
    Param("threads", int, 1, always=True, config="threads"),
    Param("max_wall", float, config="max_wall_s", help="wall-clock limit (s): stops with a checkpoint, a "
          "rerun resumes"),
    Param("out", help="output root; a run writes OUT/<label>/ (default results/angle_of_repose/<mode>)"),
    Param("calibrate", bool, group="action", table=False, help="the mu_r giving --target-deg, by bisection "
          "on the sweep in OUT (runs the sweep points that are missing)"),
    Param("report", bool, group="action", table=False, help="only tabulate the runs in OUT: sweep.csv, "
          "angle_vs_mu_rolling.png, README.md with the thesis table"),
    Param("target_deg", float, table=False, help="target angle for --calibrate (default: the thesis's for "
          "the campaign, 30.9 for campaign 1)"),
    Param("sweep", float, list(SWEEP_MU_ROLLING), nargs="+", table=False, help="mu_r values of the "
          "calibration sweep (default " + " ".join(f"{v:g}" for v in SWEEP_MU_ROLLING) + ")"),
    *RUN_PARAMS,
)
TABLE_DEFAULTS = params.table_defaults(PARAMS)            # the columns a yade-batch table may give


def build_parser():
    ap = argparse.ArgumentParser(prog="studies/angle_of_repose.py", description=(
        "Angle of repose (thesis 4.3.1): a filled cylinder lifted at 5 mm/s off a base plate under gravity; "
        "the heap's angle from 30 radial bins. Quick mode by default."))
    return params.add_to_parser(ap, PARAMS)


def table_argv(table):
    """A table row (attributes named as TABLE_DEFAULTS) as the script's options."""
    return params.row_argv(table, PARAMS)


def _cfg_for(a, mu_rolling, seed=None):
    return run_config(**params.config_kwargs(a, PARAMS), mu_rolling=mu_rolling,
                      seed=a.seed if seed is None else seed)


def configs_of(a):
    """The validated configurations the options would run (none for --report)."""
    if a.report:
        return []
    return [_cfg_for(a, v) for v in a.sweep] if a.calibrate else [_cfg_for(a, a.mu_rolling)]


def main(argv=None):
    a = build_parser().parse_args(script_argv(argv, lambda: params.batch_row_argv(PARAMS)))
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
