"""The angle-of-repose sweep, its calibration and its report.

A sweep is a folder of runs (studies/tables/angle_of_repose.table under yade-batch, or
`--calibrate`, which runs the missing points itself). The report tabulates every run, averages
the seeds at each mu_r, sets the three thesis angles beside this project's at the thesis's mu_r
and calibrates mu_r for a target angle:

  bracket: the sweep's neighbouring mu_r values whose mean angles straddle the target (the
           first crossing; every crossing is listed);
  estimate: linear interpolation inside the bracket (one regula-falsi step of the bisection);
  uncertainty: sigma_theta / slope of the bracket, sigma_theta the seed-to-seed standard
           deviation where there are seeds (else the fit error and the azimuthal spread
           over sqrt(sectors), combined).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from engine_ext.atomic_io import atomic_write_text
from studies import REPO_ROOT
from studies.repose.config import DROP_GRAVITY_FRACTION, LIFT_SPEED_M_PER_S, QUICK, THESIS_ANGLE_DEG, particles_of

THESIS_MU_ROLLING = {c: particles_of(c).mu_rolling for c in (1, 2, 3)}


def load_runs(out):
    runs = []
    for p in sorted(Path(out).glob("*/summary.json")):
        try:
            s = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if s.get("angle_deg") is not None:
            s["folder"] = p.parent.name
            runs.append(s)
    return runs


def _default_scene(s):
    """A run of the quick scene as the mode defines it (not a size or stiffness variant)."""
    p = s["parameters"]
    if s["mode"] != "quick":
        return False
    return (abs(p["cylinder_ratio"] - QUICK["cylinder_ratio"]) < 1e-9
            and abs(p["stiffness_number"] - QUICK["stiffness_number"]) < 1e-9
            and abs(p["mu"] - particles_of(s["campaign"]).mu) < 1e-12
            and abs(p.get("drop_gravity_fraction", 1.0) - DROP_GRAVITY_FRACTION) < 1e-12
            and abs(p["lift_speed_m_per_s"] - LIFT_SPEED_M_PER_S) < 1e-12)


def by_mu_rolling(runs, campaign):
    """{mu_r: dict(mean, seed_std, n, fit_error, spread)} of the default-scene runs of a campaign."""
    groups = {}
    for s in runs:
        if s["campaign"] == campaign and _default_scene(s):
            groups.setdefault(round(s["mu_rolling"], 9), []).append(s)
    out = {}
    for mur, ss in sorted(groups.items()):
        a = np.array([s["angle_deg"] for s in ss])
        out[mur] = dict(mean=float(a.mean()), seed_std=float(a.std(ddof=1)) if len(a) > 1 else None, n=len(a),
                        fit_error=float(np.mean([s["angle_fit_error_deg"] for s in ss])),
                        spread=float(np.mean([s["angle_azimuthal_spread_deg"] for s in ss])),
                        seeds=[s["seed"] for s in ss])
    return out


def calibration(table, target_deg, n_sectors=8):
    """The mu_r giving target_deg from a {mu_r: stats} sweep (module docstring)."""
    mus = sorted(table)
    ang = [table[m]["mean"] for m in mus]
    crossings = [(mus[k], mus[k + 1]) for k in range(len(mus) - 1)
                 if (ang[k] - target_deg) * (ang[k + 1] - target_deg) <= 0 and ang[k] != ang[k + 1]]
    res = dict(target_deg=target_deg, sweep=[[m, table[m]["mean"]] for m in mus], crossings=crossings,
               mu_rolling=None, uncertainty=None, bracket=None)
    if not crossings:
        res["note"] = (f"the sweep's angles ({min(ang):.2f} .. {max(ang):.2f} deg) do not reach {target_deg} deg"
                       if ang else "no runs")
        return res
    a, b = crossings[0]
    ta, tb = table[a]["mean"], table[b]["mean"]
    slope = (tb - ta) / (b - a)
    mu = a + (target_deg - ta) / slope
    stds = [table[m]["seed_std"] for m in mus if table[m]["seed_std"] is not None]
    if stds:
        sigma, src = float(np.sqrt(np.mean(np.square(stds)))), "seed-to-seed standard deviation"
    else:
        sigma = float(math.hypot(0.5 * (table[a]["fit_error"] + table[b]["fit_error"]),
                                 0.5 * (table[a]["spread"] + table[b]["spread"]) / math.sqrt(n_sectors)))
        src = "fit error and azimuthal spread / sqrt(sectors) (no seed repeats)"
    res.update(mu_rolling=float(mu), uncertainty=float(abs(sigma / slope)), bracket=[a, b], slope_deg=float(slope),
               sigma_deg=sigma, sigma_source=src)
    if len(crossings) > 1:
        res["note"] = "the sweep crosses the target more than once (noise): the first crossing is used"
    return res


def thesis_table(runs):
    rows = []
    for c in (1, 2, 3):
        t = by_mu_rolling(runs, c).get(round(THESIS_MU_ROLLING[c], 9))
        rows.append(dict(campaign=c, mu_rolling=THESIS_MU_ROLLING[c], thesis_deg=THESIS_ANGLE_DEG[c],
                         project_deg=None if t is None else t["mean"],
                         seed_std=None if t is None else t["seed_std"], n_seeds=0 if t is None else t["n"],
                         difference_deg=None if t is None else t["mean"] - THESIS_ANGLE_DEG[c]))
    return rows


def _f(x, fmt="{:.2f}"):
    return "—" if x is None else fmt.format(x)


def write_report(out, target_deg=None, campaign=1, quiet=False):
    """sweep.csv, report.json, angle_vs_mu_rolling.png and README.md in out; returns the report."""
    out = Path(out)
    runs = load_runs(out)
    target = THESIS_ANGLE_DEG[campaign] if target_deg is None else target_deg
    cal = calibration(by_mu_rolling(runs, campaign), target)
    thesis = thesis_table(runs)
    rep = dict(runs=len(runs), calibration=dict(cal, campaign=campaign), thesis_table=thesis,
               sweep={c: {str(k): v for k, v in by_mu_rolling(runs, c).items()} for c in (1, 2, 3)})
    keys = ("folder", "campaign", "mode", "mu_rolling", "seed", "n_particles", "angle_deg", "angle_fit_error_deg",
            "angle_azimuthal_spread_deg", "kinetic_energy_ratio_at_measure", "stop", "wall_time_s")
    lines = ["# angle-of-repose runs in this folder (angles in degrees; wall time in s)", ",".join(keys) +
             ",cylinder_ratio,stiffness_number"]
    for s in runs:
        lines.append(",".join(str(s[k]) for k in keys) + f",{s['parameters']['cylinder_ratio']:g},"
                     f"{s['parameters']['stiffness_number']:g}")
    atomic_write_text(out / "sweep.csv", "\n".join(lines) + "\n")
    atomic_write_text(out / "report.json", json.dumps(rep, indent=2, sort_keys=True, allow_nan=False))
    from studies.repose.figures import sweep_figure
    pts = [(s["campaign"], s["mu_rolling"], s["angle_deg"], s["angle_fit_error_deg"], s["angle_azimuthal_spread_deg"])
           for s in runs if _default_scene(s)]
    if pts:
        sweep_figure(out / "angle_vs_mu_rolling.png", pts, {r["campaign"]: (r["mu_rolling"], r["thesis_deg"])
                                                             for r in thesis}, cal)
    t_rows = "\n".join(f"| {r['campaign']} | {r['mu_rolling']:g} | {r['thesis_deg']} | {_f(r['project_deg'])} | "
                       f"{_f(r['seed_std'])} ({r['n_seeds']}) | {_f(r['difference_deg'], '{:+.2f}')} |" for r in thesis)
    all_rows = "\n".join(f"| `{s['folder']}` | {s['mu_rolling']:g} | {s['seed']} | {s['n_particles']} | "
                         f"{s['parameters']['cylinder_ratio']:g} | {s['parameters']['stiffness_number']:g} | "
                         f"{s['angle_deg']:.2f} | {s['angle_fit_error_deg']:.2f} | {s['angle_azimuthal_spread_deg']:.2f} | "
                         f"{s['kinetic_energy_ratio_at_measure']:.1e} | {s['wall_time_s']:.0f} |" for s in runs)
    try:
        shown = out.resolve().relative_to(REPO_ROOT)
    except ValueError:
        shown = out
    c_txt = (f"μ_r = **{cal['mu_rolling']:.3f} ± {cal['uncertainty']:.3f}** gives {target}° (bracket "
             f"{cal['bracket']}, slope {cal['slope_deg']:.1f}°/unit μ_r, σ_θ = {cal['sigma_deg']:.2f}° from the "
             f"{cal['sigma_source']})" if cal["mu_rolling"] is not None else cal.get("note", "no calibration"))
    txt = f"""# Angle of repose: sweep, calibration and the thesis's angles

Made by `yade -n -x studies/angle_of_repose.py --report --out {shown}` from the runs in this folder
(their own README.md and summary.json give each run's parameters, seed and scaling).

## Thesis against this project (quick scene, at the thesis's μ_r; mean over seeds)

| campaign | μ_r | thesis [°] | this project [°] | seed std [°] (seeds) | difference [°] |
|---|---|---|---|---|---|
{t_rows}

## Calibration (campaign-{campaign} particles, μ = 0.5)

{c_txt}.

## Every run

| run | μ_r | seed | N | D/d | E/(ρgd) | angle [°] | fit error [°] | azimuthal spread [°] | KE/peak | wall [s] |
|---|---|---|---|---|---|---|---|---|---|---|
{all_rows}

Figure: `angle_vs_mu_rolling.png`. Data: `sweep.csv`, `report.json`.
"""
    atomic_write_text(out / "README.md", txt)
    page = write_page(out, rep, shown)
    if not quiet:
        print(txt, flush=True)
        print(f"[angle of repose] report: {page}", flush=True)
    return rep


def finding_mark(row):
    """agrees when the thesis's angle is within twice the seed-to-seed spread of this project's
    mean; with fewer than two seeds the spread is unknown: not testable."""
    if row["project_deg"] is None or row["n_seeds"] < 2 or row["seed_std"] is None:
        return "not testable"
    return "agrees" if abs(row["difference_deg"]) <= 2.0 * row["seed_std"] else "disagrees"


def write_page(out, rep, shown=None):
    """report.html beside report.json: what was run, the thesis's angles beside this project's
    (each marked by finding_mark), the calibration, the figure and the runs' folders."""
    from studies.core import report_page as R
    out = Path(out)
    cal = rep["calibration"]
    rows = [[f"angle of repose, campaign-{r['campaign']} particles, mu_r = {r['mu_rolling']:g}", r["thesis_deg"],
             "-" if r["project_deg"] is None else f"{r['project_deg']:.2f} +- {_f(r['seed_std'])} ({r['n_seeds']} seeds)",
             finding_mark(r), "agrees: within twice the seed-to-seed spread; one seed: not testable"]
            for r in rep["thesis_table"]]
    cal_txt = (f"mu_r = {cal['mu_rolling']:.3f} +- {cal['uncertainty']:.3f} gives the target {cal['target_deg']} deg "
               f"(campaign-{cal['campaign']} particles; bracket {cal['bracket']}, slope {cal['slope_deg']:.1f} deg per "
               f"unit mu_r, sigma {cal['sigma_deg']:.2f} deg from the {cal['sigma_source']})"
               if cal.get("mu_rolling") is not None else cal.get("note", "no calibration"))
    blocks = [R.para("The angle of repose of a heap lifted out of a cylinder (thesis, section 3.4), the calibration "
                     "of the rolling resistance mu_r against it, and the thesis's angles beside this project's. "
                     "Angles in degrees; the numbers are report.json's beside this page."),
              R.heading("What was run"),
              R.para(f"{rep['runs']} runs in this folder, each with its README.md and summary.json (parameters, "
                     f"seed and scaling). The quick scene is scaled; the runs' own READMEs say how."),
              R.commands(f"yade -n -x studies/angle_of_repose.py --report --out {shown or out}"),
              R.heading("Findings: the thesis beside this run"),
              R.table(["claim", "thesis (deg)", "this project (deg)", "mark", "rule"], rows, mark_column=3),
              R.heading("Calibration"), R.para(cal_txt), R.heading("Key figures")]
    if (out / "angle_vs_mu_rolling.png").is_file():
        blocks.append(R.figure(out / "angle_vs_mu_rolling.png", "the angle of repose against mu_r, each campaign's "
                               "particles, with the thesis's angles"))
    blocks += [R.heading("Runs"), R.links([(d.name, f"{d.name}/README.md")
                                           for d in sorted(out.iterdir()) if (d / "summary.json").is_file()])]
    return R.write(out / "report.html", "Angle of repose: sweep, calibration and the thesis's angles", blocks)


def calibrate(out, cfgs, target_deg, run, quiet=False):
    """Runs the sweep points of cfgs that have no complete summary in out, then writes the report
    with the calibration for target_deg; returns the calibration."""
    if not (target_deg is not None and 0.0 < float(target_deg) < 90.0):
        raise ValueError(f"target_deg: must be in (0, 90) degrees, found {target_deg!r}")
    for cfg in cfgs:
        p = Path(out) / cfg["label"] / "summary.json"
        done = False
        if p.exists():
            try:
                done = json.loads(p.read_text()).get("angle_deg") is not None
            except ValueError:
                done = False
        if not done:
            run(cfg)
    rep = write_report(out, target_deg=float(target_deg), campaign=cfgs[0]["campaign"], quiet=quiet)
    return rep["calibration"]
