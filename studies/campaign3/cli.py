"""The command line of studies/reconsolidation.py (campaign 3), the same from /usr/bin/python3,
from yade [-n -x] and under yade-batch (studies/tables/reconsolidation.table: a row gives the
options). Refused options exit with status 2 and a one-line message naming the parameter and the
allowed range."""
from __future__ import annotations

import argparse
from pathlib import Path

from studies import REPO_ROOT as ROOT
from studies.campaign3 import config as C3
from studies.core import params, runner
from studies.core.params import RUN_PARAMS, Param
from studies.core.yade_host import entry, script_argv, wait_if_batch


# The one description of campaign 3's options (studies.core.params): the parser, the yade-batch
# columns with their defaults and a row's options derive from it; the config checks the values.
PARAMS = (
    Param("specimen", default="mono", choices=C3.SPECIMENS, always=True, config="specimen",
          help="mono (d = 1.8 mm) or poly (Toyoura x10, cut at 1.06 mm, D50 by mass 1.8 mm)"),
    Param("mode", default="quick", switch=True, choices=("quick", "reference"), always=True, config="mode",
          choice_help=("2000 particles (poly 2659), 16 mm section, E = 1e9 Pa (poured at 1e8), cyclic at 50 Hz, "
                       "reconsolidation at 5e-2 1/s (default)",
                       "10,000 particles, 30 mm section, 5 Hz, 5e-4 1/s (the thesis's rates; batch runs)")),
    Param("rate", float, help="reconsolidation strain rate (1/s, > 0; default quick 5e-2, reference 5e-4 = the "
          "thesis's '0.05 %%' read as per second)"),
    Param("target", float, table=False, help="reconsolidation target sigma'_v (kPa, > 0, compression-positive; "
          "default the specimen's sigma'_v0)"),
    Param("branches", default="all", always=True, help="'all' (every cycle before liquefaction and 'liq') or a "
          "comma list, e.g. 1,3,liq"),
    Param("worker", int, 0, always=True, help="run every WORKERS-th selected branch from this one (yade-batch "
          "rows)"),
    Param("workers", int, 1, always=True),
    Param("frequency", float, table=False, config="frequency_hz", help="cyclic frequency (Hz; default quick 50, "
          "reference 5)"),
    Param("max_cycles", int, table=False, config="max_cycles", help="cycle cap of the cyclic stage (default "
          "quick 20, reference 30)"),
    Param("young", float, table=False, config="young_Pa", help="particle E (Pa) of the shear (default 1e9)"),
    Param("prep_mu", float, table_default=-1.0, config="prep_mu", help="sliding friction during the pour and "
          "K0 (default the study's 0.5)"),
    Param("pour_young", float, table=False, config="pour_young_Pa", help="particle E (Pa) during the pour "
          "(default the thesis's 1e9, as the state-matched specimens of studies.campaign3.state_search; 1e8 "
          "names the earlier quick variant)"),
    Param("n", int, table=False, config="n", help="monodisperse-equivalent particle count (default the mode's)"),
    Param("seed", int, 0, always=True, config="seed"),
    Param("threads", int, 1, always=True, config="threads"),
    Param("out", help="output root: OUT/<specimen label>/ (default results/campaign3/<mode>)"),
    Param("summary", bool, flags=("--summary", "--report"), table=False, help="only (re)write the campaign's "
          "report (summary.json, README.md, report.html) of the branches run"),
    *RUN_PARAMS,
)
TABLE_DEFAULTS = params.table_defaults(PARAMS)            # the columns a yade-batch table may give


def build_parser():
    ap = argparse.ArgumentParser(prog="studies/reconsolidation.py", description=(
        "Campaign 3 (thesis ch. 6): undrained cyclic simple shear at gamma = 0.1 %% of a walled specimen to "
        "liquefaction, with a checkpoint at the end of every cycle, then reconsolidation from each checkpoint "
        "(the top wall down at a constant strain rate until sigma'_v is back at sigma'_v0). Quick mode by default."))
    return params.add_to_parser(ap, PARAMS)


def table_argv(table):
    """A table row (attributes named as TABLE_DEFAULTS) as the script's options."""
    return params.row_argv(table, PARAMS)


def configs_of(a):
    """The validated campaign configuration the options would run (its first branch checked too)."""
    if a.rate is not None and not a.rate > 0:
        raise ValueError(f"rate: must be > 0 1/s (the top wall compresses), found {a.rate!r}")
    if a.target is not None and not a.target > 0:
        raise ValueError(f"target: sigma'_v must be > 0 kPa (compression-positive), found {a.target!r}")
    ccfg = C3.campaign_config(**params.config_kwargs(a, PARAMS))
    C3.branch_config(ccfg, 1, rate_per_s=a.rate, target_kPa=a.target)
    return [ccfg]


def main(argv=None):
    a = build_parser().parse_args(script_argv(argv, lambda: params.batch_row_argv(PARAMS)))
    ccfg = configs_of(a)[0]     # refuse bad input before any work
    out = Path(a.out) if a.out else ROOT / "results" / "campaign3" / a.mode
    from studies.campaign3 import campaign
    if a.summary:
        result = campaign.write_summary(ccfg, out, quiet=a.quiet, partial=True)
    else:
        stage, done, result = campaign.run_campaign(ccfg, out, branches=a.branches, rate_per_s=a.rate,
                                                    target_kPa=a.target, worker=a.worker, workers=a.workers,
                                                    resume=runner.resume_mode(a), figures=not a.no_figures,
                                                    quiet=a.quiet)
        if not a.quiet:
            L = stage["cycle_of_liquefaction"]
            print(f"[campaign3 {ccfg['label']}] " + (f"liquefied in cycle {L}" if L else
                  f"no liquefaction in {stage['cycles_run']:.0f} cycles") + f"; {len(done)} branches run: " +
                  ", ".join(f"k={b['k']}: De {b['delta_e']:.2e}, C_r {b['C_r'] if b['C_r'] is None else round(b['C_r'], 5)}"
                            for b in done), flush=True)
    wait_if_batch()
    return result


def run_script():
    entry(main)
