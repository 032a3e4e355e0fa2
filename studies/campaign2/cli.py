"""The command line of studies/large_strain.py (campaign 2), the same from /usr/bin/python3, from
yade [-n -x] and under yade-batch (studies/tables/large_strain.table: a row gives the options).
Refused options exit with status 2 and a one-line message naming the parameter and the allowed
range. Amplitudes are given in percent: --amplitude 0.5 is 0.5 % strain."""
from __future__ import annotations

import argparse
from pathlib import Path

from studies import REPO_ROOT as ROOT
from studies.campaign2.config import run_config
from studies.campaign2.run import run_shear
from studies.core import params, runner
from studies.core.params import RUN_PARAMS, Param
from studies.core.yade_host import entry, script_argv, wait_if_batch


# The one description of campaign 2's options (studies.core.params): the parser, the yade-batch
# columns with their defaults and a row's options derive from it; run_config checks the values.
PARAMS = (
    Param("programme", default="monotonic", switch=True, choices=("monotonic", "cyclic"), always=True,
          config="programme", choice_help=("monotonic shear to gamma = 100 %% (default)", "cyclic shear")),
    Param("mode", default="quick", switch=True, choices=("quick", "reference"), always=True, config="mode",
          choice_help=("2000 particles, 16 mm section, the thesis's E = 1e9 Pa, rates raised up to half the "
                       "inertial limit (default)",
                       "10,000 particles, 30 mm section, the thesis's E and rates (batch runs)")),
    # in percent here and in the table; run_config takes the fraction (config_from_args)
    Param("amplitude", float, column="amplitude_pct", help="cyclic strain amplitude in PERCENT, in (0, 200] "
          "(thesis: 0.1 0.5 1 5 10 50 100)"),
    Param("frequency", float, column="frequency_hz", config="frequency_hz", help="cyclic frequency (Hz); "
          "default the thesis's 2 Hz (quick mode raises it up to half the inertial limit at small amplitudes)"),
    Param("rate", float, config="rate_per_s", help="monotonic shear rate (1/s); default 0.1 (reference) "
          "or half the inertial limit (quick)"),
    Param("strain", float, table=False, help="monotonic: final gamma in PERCENT, in (0, 200] (default 100)"),
    Param("boundary", default="walls", choices=("walls", "periodic"), always=True, config="boundary",
          help="walls (the thesis's, default) or the fully periodic variant (the cell sheared by the same "
               "gamma(t))"),
    Param("allow_over_limit", bool, config="allow_over_limit", help="run a rate above the inertial limit "
          "I = 2.5e-3 at p'0 (as the thesis's 100 %%/2 Hz and frequency-study tests); stated in the outputs"),
    Param("cycles", float, config="cycles", help="cycles to run (default: quick 10 below 50 %%, 3 at 50 %% "
          "and above; reference 20 and 10); a run also stops at complete liquefaction"),
    Param("n", int, config="n", help="particles (default: the mode's)"),
    Param("young", float, config="young_Pa", help="particle E in Pa (walls 100x); default the thesis's 1e9 "
          "(1e8: the earlier quick campaign's named variant, labelled _E1e+08)"),
    Param("prep_mu", float, table_default=-1.0, config="prep_mu", help="the particles' sliding friction "
          "during the pour and K0 consolidation, in [0, 2] (default: the study's 0.5, as the thesis); a "
          "preparation experiment: lower gives a denser specimen"),
    Param("seed", int, 0, always=True, config="seed"),
    Param("threads", int, 1, always=True, config="threads"),
    Param("specimen", table=False, config="specimen", help="a campaign-2 specimen file (walled, or periodic "
          "with --boundary periodic) instead of the cached one"),
    Param("max_wall", float, config="max_wall_s", help="wall-clock limit (s): stops with a checkpoint"),
    Param("out", help="output root; a run writes OUT/<label>/ (default results/campaign2/<mode>)"),
    Param("report", bool, table=False, help="only write the campaign report of the runs in OUT (summary "
          "table, thesis-against-this-run findings, comparison figures)"),
    *RUN_PARAMS,
)
TABLE_DEFAULTS = params.table_defaults(PARAMS)            # the columns a yade-batch table may give


def build_parser():
    ap = argparse.ArgumentParser(prog="studies/large_strain.py", description=(
        "Campaign 2 (thesis ch. 5): undrained monotonic and cyclic simple shear to 100 %% strain of a walled "
        "specimen (x-y periodic, bottom wall driven, top wall fixed, no-slip and no-roll walls), or of a "
        "periodic cell. Quick mode by default."))
    return params.add_to_parser(ap, PARAMS)


def table_argv(table):
    """A table row (attributes named as TABLE_DEFAULTS) as the script's options."""
    return params.row_argv(table, PARAMS)


def config_from_args(a):
    if a.amplitude is not None and not (0.0 < a.amplitude <= 200.0):
        raise ValueError(f"amplitude: must be in (0, 200] percent, found {a.amplitude!r}")
    if a.strain is not None and not (0.0 < a.strain <= 200.0):
        raise ValueError(f"strain: must be in (0, 200] percent, found {a.strain!r}")
    return run_config(**params.config_kwargs(a, PARAMS),
                      amplitude=None if a.amplitude is None else a.amplitude / 100.0,
                      gamma_max=None if a.strain is None else a.strain / 100)


def configs_of(a):
    """The validated configurations the options would run (none for --report)."""
    return [] if a.report else [config_from_args(a)]


def main(argv=None):
    a = build_parser().parse_args(script_argv(argv, lambda: params.batch_row_argv(PARAMS)))
    out = Path(a.out) if a.out else ROOT / "results" / "campaign2" / a.mode
    if a.report:
        from studies.campaign2 import report
        result = report.write_report(out, quiet=a.quiet)
    else:
        cfg = config_from_args(a)
        resume = runner.resume_mode(a)
        result = run_shear(cfg, out, resume=resume, figures=not a.no_figures, quiet=a.quiet)
        if not a.quiet and result:
            print(f"[{cfg['label']}] peak tau {result['tau_peak_kPa']:.2f} kPa at gamma "
                  f"{100 * result['gamma_at_peak_tau']:.1f} %, p' {result['p_at_peak_kPa']:.2f} kPa; stop "
                  f"{result['stop']}; wall {result['wall_time_s']:.0f} s; outputs in {out / cfg['label']}", flush=True)
    wait_if_batch()
    return result


def run_script():
    entry(main)
