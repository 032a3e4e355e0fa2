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
from studies.core import runner
from studies.core.yade_host import entry, read_table_row, script_argv, wait_if_batch


def build_parser():
    ap = argparse.ArgumentParser(prog="studies/large_strain.py", description=(
        "Campaign 2 (thesis ch. 5): undrained monotonic and cyclic simple shear to 100 %% strain of a walled "
        "specimen (x-y periodic, bottom wall driven, top wall fixed, no-slip and no-roll walls), or of a "
        "periodic cell. Quick mode by default."))
    p = ap.add_mutually_exclusive_group()
    p.add_argument("--monotonic", dest="programme", action="store_const", const="monotonic",
                   help="monotonic shear to gamma = 100 %% (default)")
    p.add_argument("--cyclic", dest="programme", action="store_const", const="cyclic", help="cyclic shear")
    ap.set_defaults(programme="monotonic")
    m = ap.add_mutually_exclusive_group()
    m.add_argument("--quick", dest="mode", action="store_const", const="quick",
                   help="2000 particles, 16 mm section, the thesis's E = 1e9 Pa, rates raised up to half the "
                        "inertial limit (default)")
    m.add_argument("--reference", dest="mode", action="store_const", const="reference",
                   help="10,000 particles, 30 mm section, the thesis's E and rates (batch runs)")
    ap.set_defaults(mode="quick")
    ap.add_argument("--amplitude", type=float, default=None, help="cyclic strain amplitude in PERCENT, in (0, 200] "
                    "(thesis: 0.1 0.5 1 5 10 50 100)")
    ap.add_argument("--frequency", type=float, default=None, help="cyclic frequency (Hz); default the thesis's "
                    "2 Hz (quick mode raises it up to half the inertial limit at small amplitudes)")
    ap.add_argument("--rate", type=float, default=None, help="monotonic shear rate (1/s); default 0.1 (reference) "
                    "or half the inertial limit (quick)")
    ap.add_argument("--strain", type=float, default=None, help="monotonic: final gamma in PERCENT, in (0, 200] "
                    "(default 100)")
    ap.add_argument("--boundary", choices=("walls", "periodic"), default="walls", help="walls (the thesis's, "
                    "default) or the fully periodic variant (the cell sheared by the same gamma(t))")
    ap.add_argument("--allow-over-limit", action="store_true", help="run a rate above the inertial limit "
                    "I = 2.5e-3 at p'0 (as the thesis's 100 %%/2 Hz and frequency-study tests); stated in the outputs")
    ap.add_argument("--cycles", type=float, default=None, help="cycles to run (default: quick 10 below 50 %%, "
                    "3 at 50 %% and above; reference 20 and 10); a run also stops at complete liquefaction")
    ap.add_argument("--n", type=int, default=None, help="particles (default: the mode's)")
    ap.add_argument("--young", type=float, default=None, help="particle E in Pa (walls 100x); default the thesis's 1e9 "
                    "(1e8: the earlier quick campaign's named variant, labelled _E1e+08)")
    ap.add_argument("--prep-mu", type=float, default=None, help="the particles' sliding friction during the "
                    "pour and K0 consolidation, in [0, 2] (default: the study's 0.5, as the thesis); a preparation "
                    "experiment: lower gives a denser specimen")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--specimen", default=None, help="a campaign-2 specimen file (walled, or periodic with "
                    "--boundary periodic) instead of the cached one")
    ap.add_argument("--max-wall", type=float, default=None, help="wall-clock limit (s): stops with a checkpoint")
    ap.add_argument("--out", default=None, help="output root; a run writes OUT/<label>/ (default "
                    "results/campaign2/<mode>)")
    ap.add_argument("--report", action="store_true", help="only write the campaign report of the runs in OUT "
                    "(summary table, thesis-against-this-run findings, comparison figures)")
    runner.add_run_options(ap)
    return ap


# the columns a yade-batch table may give, with their defaults (0 or '' keeps the default)
TABLE_DEFAULTS = dict(programme="monotonic", amplitude_pct=0.0, frequency_hz=0.0, rate=0.0, boundary="walls",
                      allow_over_limit=0, mode="quick", cycles=0.0, out="", threads=1, n=0, seed=0, young=0.0,
                      max_wall=0.0, prep_mu=-1.0)


def _yade_table_argv():
    """A yade-batch row's columns as options; None outside a batch."""
    table = read_table_row(TABLE_DEFAULTS)
    return None if table is None else table_argv(table)


def table_argv(table):
    """A table row (attributes named as TABLE_DEFAULTS) as the script's options."""
    argv = ["--" + table.programme, "--" + table.mode, "--boundary", table.boundary, "--threads",
            str(int(table.threads)), "--seed", str(int(table.seed))]
    if int(table.allow_over_limit):
        argv.append("--allow-over-limit")
    for column, option in (("amplitude_pct", "--amplitude"), ("frequency_hz", "--frequency"), ("rate", "--rate"),
                           ("cycles", "--cycles"), ("young", "--young"), ("max_wall", "--max-wall")):
        if float(getattr(table, column)):
            argv += [option, repr(float(getattr(table, column)))]
    if float(table.prep_mu) >= 0:
        argv += ["--prep-mu", repr(float(table.prep_mu))]
    if int(table.n):
        argv += ["--n", str(int(table.n))]
    if table.out:
        argv += ["--out", str(table.out)]
    return argv


def config_from_args(a):
    if a.amplitude is not None and not (0.0 < a.amplitude <= 200.0):
        raise ValueError(f"amplitude: must be in (0, 200] percent, found {a.amplitude!r}")
    if a.strain is not None and not (0.0 < a.strain <= 200.0):
        raise ValueError(f"strain: must be in (0, 200] percent, found {a.strain!r}")
    return run_config(programme=a.programme, amplitude=None if a.amplitude is None else a.amplitude / 100.0,
                      frequency_hz=a.frequency, rate_per_s=a.rate, mode=a.mode, boundary=a.boundary,
                      cycles=a.cycles, n=a.n, seed=a.seed, threads=a.threads, allow_over_limit=a.allow_over_limit,
                      young_Pa=a.young, prep_mu=a.prep_mu, gamma_max=None if a.strain is None else a.strain / 100, max_wall_s=a.max_wall, specimen=a.specimen)


def configs_of(a):
    """The validated configurations the options would run (none for --report)."""
    return [] if a.report else [config_from_args(a)]


def main(argv=None):
    a = build_parser().parse_args(script_argv(argv, _yade_table_argv))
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
