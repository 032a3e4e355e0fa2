"""Issue 28's report of campaigns 2 and 3 on the state-matched walled specimens: adds to
results/campaigns23_state/report.json (whose `specimens[label]` studies.campaign3.state_search
writes) the runs made on the chosen files, under the keys the issue names:

- `campaign3[label]`: `liquefaction_cycle`, `sigma_v_end_of_cycle_kPa[]` (beside the thesis's
  table 6.1), `Zm_at_liquefaction`, and `delta_e_liquefied_extrapolated` (the liquefied branch's
  liquefied Delta e at several rates, fitted as log Delta e against log rate and extrapolated to
  the thesis's 5e-4 1/s, with the fit's standard error, from the rates faster than it; None
  below two), and `delta_e_liquefied_at_thesis_rate` (the branch run at 5e-4 1/s itself, if any);
- `campaign2["<A> %"]` for each cyclic amplitude, and `campaign2["monotonic"]`: `liquefied`,
  `cycles_to_liquefaction` and `fluid_like_after_reversal` (the median strain, after each strain
  reversal, over which p' of the cube stays below 1 kPa; fluid-like when it is at least 1 %).

A run belongs to a state-matched specimen when its summary names that specimen's file.

    /usr/bin/python3 -m studies.campaign3.state_report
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
from studies.campaign2 import specimen as SP
from studies.campaign3 import config as C3
from studies.core.runner import read_columns

OUT = REPO_ROOT / "results" / "campaigns23_state"
C2_RUNS = REPO_ROOT / "results" / "campaign2" / "quick"
C3_RUNS = REPO_ROOT / "results" / "campaign3" / "quick"
FLUID_P_KPA = 1.0            # campaign 2's liquefaction threshold of the cube
FLUID_MIN_STRAIN = 0.01      # fluid-like: p' below FLUID_P_KPA over at least 1 % strain after a reversal


def chosen_file(label, rec):
    """The specimen file of a state-matched label (the walled cache's name for its knob)."""
    specimen = "poly" if label.startswith("poly") else "mono"
    cfg = C3.campaign_config(specimen, "quick", prep_mu=rec["knob"]["value"])
    return SP.specimen_file(SP.DEFAULT_CACHE, cfg["n_particles"], cfg["width_m"], rec["young_Pa"], 0,
                            rec["knob"]["value"], specimen == "poly", None, rec["knob"].get("inlet_drop_m")).name


def fluid_strain_after_reversals(gamma, p_kPa):
    """Median over the strain reversals (extrema of gamma) of the strain span after each over
    which p' stays below FLUID_P_KPA; None without a reversal."""
    g, p = np.asarray(gamma), np.asarray(p_kPa)
    dg = np.sign(np.diff(g))
    turns = [k + 1 for k in range(len(dg) - 1) if dg[k] != 0 and dg[k + 1] != 0 and dg[k] != dg[k + 1]]
    spans = []
    for a, b in zip(turns, turns[1:] + [len(g) - 1]):
        seg = np.nonzero(p[a:b + 1] >= FLUID_P_KPA)[0]
        end = a + (int(seg[0]) if len(seg) else b - a)
        spans.append(abs(g[end] - g[a]))
    return float(np.median(spans)) if spans else None


def campaign2_runs(file_name, root=C2_RUNS):
    """{'<A> %' or 'monotonic': record} of campaign 2's runs on the named specimen file."""
    out = {}
    for s_path in sorted(Path(root).glob("*/summary.json")):
        s = json.loads(s_path.read_text())
        if Path(((s.get("specimen") or {}).get("file")) or "").name != file_name or s.get("boundary") != "walls":
            continue
        c = read_columns(s_path.parent / "timeseries.csv")
        span = fluid_strain_after_reversals(c["gamma"], c["p_kPa"]) if s["programme"] == "cyclic" else None
        key = "monotonic" if s["programme"] == "monotonic" else f"{100 * s['amplitude']:g} %"
        out[key] = dict(label=s_path.parent.name, liquefied=bool(s.get("liquefied")),
                        cycles_to_liquefaction=s.get("cycles_to_liquefaction"), cycles_run=s.get("cycles_run"),
                        frequency_hz=s.get("frequency_hz"), stop=s.get("stop"),
                        fluid_strain_after_reversal=span,
                        fluid_like_after_reversal=None if span is None else span >= FLUID_MIN_STRAIN,
                        tau_peak_kPa=s.get("tau_peak_kPa"), tau_stable_kPa=s.get("tau_stable_kPa"),
                        shear_band_z_over_H=s.get("shear_band_z_over_H"), wall_time_s=s.get("wall_time_s"))
    return out


def extrapolate(rates, values, to_rate=C3.THESIS_RATE_PER_S):
    """(value at to_rate, its standard error, exponent b) of log v = a + b log rate; the error
    from the fit's residuals (None with two points, which the line passes through)."""
    x, y = np.log10(np.asarray(rates, float)), np.log10(np.asarray(values, float))
    A = np.stack([np.ones_like(x), x], 1)
    coef, res, *_ = np.linalg.lstsq(A, y, rcond=None)
    x0 = math.log10(to_rate)
    y0 = float(coef[0] + coef[1] * x0)
    se = None
    if len(x) > 2:
        s2 = float(np.sum((y - A @ coef) ** 2) / (len(x) - 2))
        cov = s2 * np.linalg.inv(A.T @ A)
        se_log = math.sqrt(float(np.array([1, x0]) @ cov @ np.array([1, x0])))
        se = 10 ** y0 * math.log(10) * se_log
    return 10 ** y0, se, float(coef[1])


def fit_and_measured(rate_values, to_rate=C3.THESIS_RATE_PER_S):
    """(the extrapolation to to_rate from the faster rates only, or None below two; the value
    measured at to_rate itself, or None): a run at the thesis's rate tests the line, it does
    not join it."""
    at = [v for r, v in rate_values if abs(r / to_rate - 1) < 1e-9]
    faster = [(r, v) for r, v in rate_values if r > to_rate * (1 + 1e-9)]
    ex = None
    if len({r for r, _ in faster}) >= 2:
        v, se, b = extrapolate(*zip(*faster), to_rate=to_rate)
        ex = dict(value=v, standard_error=se, exponent=b, rates_per_s=[r for r, _ in faster], to_rate_per_s=to_rate)
    return ex, (at[0] if at else None)


def campaign3_run(label, root=C3_RUNS):
    """campaign3[label]'s record from results/campaign3/quick/<label>/, or None if not run."""
    d = Path(root) / label
    if (d / "summary.json").is_file():
        s = json.loads((d / "summary.json").read_text())
    elif (d / "cycles.json").is_file():     # the campaign summary waits for every branch: read what ran
        s = json.loads((d / "cycles.json").read_text())
        s["branches"] = [json.loads(p.read_text()) for p in sorted(d.glob("branch_*/summary.json"))]
        s["rate_study"] = [b for b in s["branches"] if b.get("k") == "liq"]
    else:
        return None
    cyc = json.loads((d / "cyclic" / "summary.json").read_text()) if (d / "cyclic" / "summary.json").is_file() else {}
    rate_all = [(b["rate_per_s"], b["delta_e_liquefied"]) for b in s.get("rate_study") or []
                if b["k"] == "liq" and b.get("delta_e_liquefied")]
    ex, measured = fit_and_measured(rate_all)
    th = C3.THESIS["poly" if label.startswith("poly") else "mono"]
    liq = next((b for b in s.get("branches") or [] if b.get("k") == "liq" and C3.is_main_rate(
        dict(mode="quick"), b.get("rate_per_s", C3.MODE["quick"]["rate_per_s"]))), None)
    return dict(liquefaction_cycle=s.get("cycle_of_liquefaction"), cycles_run=s.get("cycles_run"),
                cycles_to_p_below_1kPa=cyc.get("cycles_to_liquefaction"),    # campaign 2's criterion, of the cube
                sigma_v_end_of_cycle_kPa=s.get("sv_end_of_cycle_kPa") or [],
                Zm_at_liquefaction=None if liq is None else liq.get("Zm_start"),     # the liquefied branch's start
                delta_e_liquefied_extrapolated=ex, delta_e_liquefied_at_thesis_rate=measured,
                liquefied_branch_at_quick_rate=liq,
                thesis=dict(liquefaction_cycle=th["cycle_of_liquefaction"], liquefied_split=th["liquefied_split"],
                            table_6_1=th["table"]))


def write(out=OUT):
    p = out / "report.json"
    rep = json.loads(p.read_text())
    rep["campaign3"], rep["campaign2"] = {}, {}
    for label, rec in rep.get("specimens", {}).items():
        name = chosen_file(label, rec)
        specimen = "poly" if label.startswith("poly") else "mono"
        # campaign 3 names the knob (--prep-mu), so that its specimen is the state search's file
        c3 = campaign3_run(C3.campaign_config(specimen, "quick", prep_mu=rec["knob"]["value"])["label"])
        if c3 is not None:
            rep["campaign3"][label] = dict(c3, specimen_file=name)
        if specimen == "mono":     # campaign 2 runs the monodisperse specimen, as the thesis's chapter 5
            rep["campaign2"] = dict(campaign2_runs(name), specimen_file=name,
                                    fluid_like_criterion=f"p' < {FLUID_P_KPA:g} kPa over >= "
                                                         f"{100 * FLUID_MIN_STRAIN:g} % strain after a reversal (median)")
    atomic_write_text(p, json.dumps(rep, indent=1, default=float))
    return rep


def main(argv=None):
    argparse.ArgumentParser(prog="studies.campaign3.state_report", description=__doc__.split("\n\n")[0]).parse_args(argv)
    rep = write()
    print(f"[state report] {OUT / 'report.json'}: campaign3 {sorted(rep['campaign3'])}, campaign2 "
          f"{sorted(k for k in rep['campaign2'] if k.endswith('%') or k == 'monotonic')}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
