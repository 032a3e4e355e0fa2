"""The command line of studies/reconsolidation.py (campaign 3), the same from /usr/bin/python3,
from yade [-n -x] and under yade-batch (studies/tables/reconsolidation.table: a row gives the
options). Refused options exit with status 2 and a one-line message naming the parameter and the
allowed range."""
from __future__ import annotations

import argparse
from pathlib import Path

from studies import REPO_ROOT as ROOT
from studies.campaign3 import config as C3
from studies.core import runner
from studies.core.yade_host import entry, read_table_row, script_argv, wait_if_batch


def build_parser():
    ap = argparse.ArgumentParser(prog="studies/reconsolidation.py", description=(
        "Campaign 3 (thesis ch. 6): undrained cyclic simple shear at gamma = 0.1 %% of a walled specimen to "
        "liquefaction, with a checkpoint at the end of every cycle, then reconsolidation from each checkpoint "
        "(the top wall down at a constant strain rate until sigma'_v is back at sigma'_v0). Quick mode by default."))
    ap.add_argument("--specimen", choices=C3.SPECIMENS, default="mono", help="mono (d = 1.8 mm) or poly (Toyoura "
                    "x10, cut at 1.06 mm, D50 by mass 1.8 mm)")
    m = ap.add_mutually_exclusive_group()
    m.add_argument("--quick", dest="mode", action="store_const", const="quick", help="2000 particles (poly 2659), "
                   "16 mm section, E = 1e9 Pa (poured at 1e8), cyclic at 50 Hz, reconsolidation at 5e-2 1/s (default)")
    m.add_argument("--reference", dest="mode", action="store_const", const="reference", help="10,000 particles, "
                   "30 mm section, 5 Hz, 5e-4 1/s (the thesis's rates; batch runs)")
    ap.set_defaults(mode="quick")
    ap.add_argument("--rate", type=float, default=None, help="reconsolidation strain rate (1/s, > 0; default quick "
                    "5e-2, reference 5e-4 = the thesis's '0.05 %%' read as per second)")
    ap.add_argument("--target", type=float, default=None, help="reconsolidation target sigma'_v (kPa, > 0, "
                    "compression-positive; default the specimen's sigma'_v0)")
    ap.add_argument("--branches", default="all", help="'all' (every cycle before liquefaction and 'liq') or a comma "
                    "list, e.g. 1,3,liq")
    ap.add_argument("--worker", type=int, default=0, help="run every WORKERS-th selected branch from this one "
                    "(yade-batch rows)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--frequency", type=float, default=None, help="cyclic frequency (Hz; default quick 50, "
                    "reference 5)")
    ap.add_argument("--max-cycles", type=int, default=None, help="cycle cap of the cyclic stage (default quick 20, "
                    "reference 30)")
    ap.add_argument("--young", type=float, default=None, help="particle E (Pa) of the shear (default 1e9)")
    ap.add_argument("--prep-mu", type=float, default=None, help="sliding friction during the pour and K0 "
                    "(default the study's 0.5)")
    ap.add_argument("--pour-young", type=float, default=None, help="particle E (Pa) during the pour (default the "
                    "thesis's 1e9, as the state-matched specimens of studies.campaign3.state_search; 1e8 names the "
                    "earlier quick variant)")
    ap.add_argument("--n", type=int, default=None, help="monodisperse-equivalent particle count (default the mode's)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None, help="output root: OUT/<specimen label>/ (default results/campaign3/<mode>)")
    ap.add_argument("--summary", "--report", dest="summary", action="store_true",
                    help="only (re)write the campaign's report (summary.json, README.md, report.html) of the branches run")
    runner.add_run_options(ap)
    return ap


# the columns a yade-batch table may give, with their defaults (0 or '' keeps the default)
TABLE_DEFAULTS = dict(specimen="mono", mode="quick", rate=0.0, branches="all", worker=0, workers=1, out="", threads=1,
                      seed=0, prep_mu=-1.0)


def _yade_table_argv():
    """A yade-batch row's columns as options; None outside a batch."""
    table = read_table_row(TABLE_DEFAULTS)
    return None if table is None else table_argv(table)


def table_argv(table):
    """A table row (attributes named as TABLE_DEFAULTS) as the script's options."""
    argv = ["--specimen", table.specimen, "--" + table.mode, "--branches", str(table.branches), "--worker",
            str(int(table.worker)), "--workers", str(int(table.workers)), "--threads", str(int(table.threads)),
            "--seed", str(int(table.seed))]
    if float(table.prep_mu) >= 0:
        argv += ["--prep-mu", repr(float(table.prep_mu))]
    if float(table.rate):
        argv += ["--rate", repr(float(table.rate))]
    if table.out:
        argv += ["--out", str(table.out)]
    return argv


def configs_of(a):
    """The validated campaign configuration the options would run (its first branch checked too)."""
    if a.rate is not None and not a.rate > 0:
        raise ValueError(f"rate: must be > 0 1/s (the top wall compresses), found {a.rate!r}")
    if a.target is not None and not a.target > 0:
        raise ValueError(f"target: sigma'_v must be > 0 kPa (compression-positive), found {a.target!r}")
    ccfg = C3.campaign_config(a.specimen, a.mode, seed=a.seed, threads=a.threads, frequency_hz=a.frequency,
                              max_cycles=a.max_cycles, prep_mu=a.prep_mu, young_Pa=a.young, n=a.n,
                              pour_young_Pa=a.pour_young)
    C3.branch_config(ccfg, 1, rate_per_s=a.rate, target_kPa=a.target)
    return [ccfg]


def main(argv=None):
    a = build_parser().parse_args(script_argv(argv, _yade_table_argv))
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
