"""Campaign 1's report: gathers every job's summary.json into one report (markdown, JSON, PNG
and report.html).

    /usr/bin/python3 studies/rayleigh.py --report [--out DIR]       (also sh.py, love.py)
    /usr/bin/python3 -m studies.campaign1.report [ROOT ...] [--out DIR]

ROOT (default results/campaign1/quick) is searched recursively for */summary.json (the
folders written by studies/sh.py, love.py, rayleigh.py or yade-batch with
studies/tables/campaign1.table). Writes DIR/campaign1_report.md, DIR/campaign1_report.json,
DIR/rnde.png (RNDE against AR and RSN for each density), DIR/eqv_at_liquefaction.png and
DIR/esrr_vs_eqv_all.png and DIR/report.html (default DIR: the first ROOT).

RNDE is recomputed here: NDE at initial liquefaction of a path divided by that of SHV at
the same void-ratio label e (runs that did not liquefy have none). The "thesis vs this
run" table checks the findings reported for campaign 1 (spec/campaigns.md); each row says
agrees / disagrees / not testable, with the numbers.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from studies.campaign1 import report_extra
from studies.campaign1.measures import collapse_index
from studies.campaign1.outputs import rnde_group, rnde_of
from studies.core import report_page as R

ROOT = Path(__file__).resolve().parents[2]

FAMILY_ORDER = ("sh", "love", "rayleigh")


def _family(path):
    return "rayleigh" if path.startswith("Rayleigh") else ("love" if path.startswith("Love") else "sh")


def _param(path):
    if path.startswith("Love_AR"):
        return float(path[len("Love_AR"):])
    if path.startswith("Rayleigh_RSN"):
        return float(path[len("Rayleigh_RSN"):])
    return None


def gather(roots):
    runs = []
    for r in roots:
        for p in sorted(Path(r).rglob("summary.json")):
            try:
                s = json.loads(p.read_text())
            except (OSError, ValueError) as exc:
                print(f"[summary] skipped {p}: {exc}", file=sys.stderr)
                continue
            if "path" not in s or "e" not in s:
                continue
            s["_dir"] = str(p.parent)
            runs.append(s)
    # one run per (path, group): the latest file wins if several roots hold the same label
    best = {}
    for s in runs:
        best[(s["path"],) + rnde_group(s)] = s
    out = list(best.values())
    for s, (rnde, _) in zip(out, rnde_of(out)):
        s["rnde"] = rnde
        s["_family"] = _family(s["path"])
        s["_param"] = _param(s["path"])
    out.sort(key=lambda s: (float(s["e"]), FAMILY_ORDER.index(s["_family"]), s["_param"] or 0.0, s["path"]))
    return out


def _read_series(d):
    f = Path(d) / "timeseries.csv"
    if not f.exists():
        return None
    from studies.core.runner import read_timeseries
    names, A = read_timeseries(f)
    return {n: A[:, k] for k, n in enumerate(names)} if len(A) else None


def z_at_collapse_start(series):
    """Z at the start of the output interval with the largest drop of log10 p' (the sudden
    onset of liquefaction), or None. The stop step itself has already lost the network."""
    if series is None or "Z" not in series or len(series["p_kPa"]) < 2:
        return None
    return float(series["Z"][collapse_index(series["p_kPa"])])


def esrr_fluctuation(series, outputs_per_cycle):
    """Mean over the full cycles of (max - min of ESRR within the cycle) - |net change|:
    the oscillating part of ESRR (the thesis: smallest under Love AR = 1)."""
    if series is None:
        return None
    e, c = series["ESRR"], series["cycle"]
    vals = []
    for k in range(int(math.floor(c[-1]))):
        m = (c >= k) & (c <= k + 1)
        if m.sum() < 4:
            continue
        seg = e[m]
        vals.append(float(seg.max() - seg.min() - abs(seg[-1] - seg[0])))
    return float(np.mean(vals)) if vals else None


def _fmt(x, f="{:.3g}"):
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return f.format(x)


def findings(runs):
    """Rows of the thesis-vs-this-run table: (finding, thesis, this run, status)."""
    rows = []
    by_e = {}
    for s in runs:
        by_e.setdefault(float(s["e"]), []).append(s)

    def status(ok):
        return "not testable" if ok is None else ("agrees" if ok else "disagrees")

    # 1. liquefaction rate in eps*_eqv: Rayleigh > Love > SH  <=>  eps_eqv at liquefaction R < L < SH
    txt, oks = [], []
    for e, rs in sorted(by_e.items()):
        fam = {}
        for s in rs:
            if s.get("liquefied") and s.get("eps_eqv_at_liquefaction") is not None:
                fam.setdefault(s["_family"], []).append(s["eps_eqv_at_liquefaction"])
        if all(f in fam for f in FAMILY_ORDER):
            m = {f: float(np.mean(v)) for f, v in fam.items()}
            ok = m["rayleigh"] < m["love"] < m["sh"]
            oks.append(ok)
            txt.append(f"e={e:g}: mean ε*_eqv at liquefaction SH {m['sh']:.4f}, Love {m['love']:.4f}, "
                       f"Rayleigh {m['rayleigh']:.4f}")
        else:
            txt.append(f"e={e:g}: families liquefied: {', '.join(sorted(fam)) or 'none'}")
    rows.append(("Liquefaction rate in ε*_eqv: Rayleigh > Love > SH (less ε*_eqv to liquefy)",
                 "Rayleigh > Love > SH", "; ".join(txt) or "no runs",
                 status(None if not oks else all(oks))))

    # 2. RNDE Love 0.8-1.0
    lv = [(s["e"], s["path"], s["rnde"]) for s in runs if s["_family"] == "love" and s["rnde"] is not None]
    rows.append(("RNDE of Love paths", "0.8–1.0", ", ".join(f"{p} e={e:g}: {r:.3f}" for e, p, r in lv) or "none",
                 status(None if not lv else all(0.8 <= r <= 1.0 for _, _, r in lv))))

    # 3. Rayleigh RNDE < 0.5 for RSN <= 1, nearly equal
    ry = [(s["e"], s["path"], s["rnde"]) for s in runs
          if s["_family"] == "rayleigh" and s["_param"] is not None and s["_param"] <= 1 and s["rnde"] is not None]
    spread = None
    if ry:
        for e in sorted({x[0] for x in ry}):
            v = [r for ee, _, r in ry if ee == e]
            if len(v) > 1:
                spread = max(spread or 0.0, (max(v) - min(v)) / max(np.mean(v), 1e-300))
    rows.append(("RNDE of Rayleigh paths with RSN ≤ 1", "< 0.5, nearly the same for all RSN ≤ 1",
                 (", ".join(f"{p} e={e:g}: {r:.3f}" for e, p, r in ry) +
                  ("" if spread is None else f"; max relative spread {spread:.2f}")) or "none",
                 status(None if not ry else all(r < 0.5 for _, _, r in ry))))

    # 4. AR=1 lowest among Love
    oks, txt = [], []
    for e, rs in sorted(by_e.items()):
        v = {s["_param"]: s["rnde"] for s in rs if s["_family"] == "love" and s["rnde"] is not None}
        if 1.0 in v and len(v) >= 2:
            oks.append(v[1.0] <= min(v.values()))
            txt.append(f"e={e:g}: " + ", ".join(f"AR={a:g}: {r:.3f}" for a, r in sorted(v.items())))
    rows.append(("Lowest RNDE among Love paths", "AR = 1", "; ".join(txt) or "not enough Love runs with RNDE",
                 status(None if not oks else all(oks))))

    # 5. RNDE lower for the denser specimen
    es = sorted(by_e)
    ok5, txt = None, ""
    if len(es) >= 2:
        lo, hi = es[0], es[-1]
        pairs = []
        for s in by_e[lo]:
            o = next((x for x in by_e[hi] if x["path"] == s["path"]), None)
            if o is not None and s["rnde"] is not None and o["rnde"] is not None and s["path"] != "SHV":
                pairs.append((s["path"], s["rnde"], o["rnde"]))
        if pairs:
            ok5 = all(a < b for _, a, b in pairs)
            txt = ", ".join(f"{p}: e={lo:g} {a:.3f} vs e={hi:g} {b:.3f}" for p, a, b in pairs)
    rows.append(("RNDE for the denser specimen", "lower", txt or "needs RNDE at two densities", status(ok5)))

    # 6. ESRR fluctuates least under Love AR = 1
    oks, txt = [], []
    for e, rs in sorted(by_e.items()):
        fl = {s["path"]: s.get("_esrr_fluct") for s in rs if s.get("_esrr_fluct") is not None}
        if "Love_AR1" in fl and len(fl) >= 2:
            low = min(fl, key=fl.get)
            oks.append(low == "Love_AR1")
            txt.append(f"e={e:g}: smallest {low} ({fl[low]:.2e}); Love_AR1 {fl['Love_AR1']:.2e}")
    rows.append(("ESRR fluctuation (within-cycle range minus net change)", "least under Love AR = 1",
                 "; ".join(txt) or "not available", status(None if not oks else all(oks))))

    # 7. Z near 2 at liquefaction: Z at the start of the sudden collapse (the output interval with
    #    the largest drop of log p'); the last output before the stop and the stop step itself come
    #    after the collapse and have already lost nearly every contact.
    z = [(s["path"], s["e"], s.get("_z_collapse"), s.get("z_previous_output")) for s in runs
         if s.get("liquefied") and s.get("_z_collapse") is not None]
    rows.append(("Z at initial liquefaction", "near 2 on every path (sudden onset)",
                 (f"Z at the start of the one-interval collapse of p': {min(v for _, _, v, _ in z):.3f} – "
                  f"{max(v for _, _, v, _ in z):.3f} over {len(z)} runs (after it, at the last output before "
                  f"p' < 1e-3 kPa: {min(w for *_, w in z if w is not None):.3f} – "
                  f"{max(w for *_, w in z if w is not None):.3f})") if z else "none",
                 status(None if not z else all(abs(v - 2.0) <= 0.5 for _, _, v, _ in z))))

    # 8. sudden drop: p' from ~1e-1 to ~1e-5 kPa within one output interval
    d = [(s["path"], s["e"], s.get("p_previous_output_kPa"), s.get("p_at_liquefaction_kPa")) for s in runs
         if s.get("liquefied") and s.get("p_previous_output_kPa") is not None]
    dts = sorted({s.get("parameters", {}).get("output_interval_s") for s in runs if s.get("liquefied")} - {None})
    rows.append(("p' drop at liquefaction within one output interval", "from about 1e-1 to about 1e-5 kPa "
                 "(output interval 0.002 s at 5 Hz)",
                 ("; ".join(f"{p} e={e:g}: {a:.2e} → {b:.2e} kPa" for p, e, a, b in d) +
                  (f" (output interval {', '.join(f'{x:.3g}' for x in dts)} s; the run stops at the "
                   "threshold, so the lower value cannot go below it)" if d else "")) or "none",
                 status(None if not d else all(a >= 1e-2 for _, _, a, _ in d))))

    # 10. every path outlives the 10-cycle ramp (Fig. 4.21: RSN 0, RSN 1 and SHV in the 11th cycle)
    ramp = max([float((s.get("parameters") or {}).get("ramp_cycles", 10.0)) for s in runs] or [10.0])
    # a run decides it once it liquefied, or ran past the ramp's next cycle without liquefying
    done = [s for s in runs if s.get("liquefied") or (s.get("stop_reason") == "max_cycles" and
                                                      float(s.get("cycles_run") or 0.0) > ramp + 1.0)]
    early = [s for s in done if s.get("liquefied") and s["cycles_to_liquefaction"] <= ramp + 1.0]
    rows.append(("Every path outlives the amplitude ramp", f"yes: still standing in the {int(ramp) + 1}th cycle",
                 (f"{len(done) - len(early)} of {len(done)} runs pass cycle {ramp + 1:g}; liquefied by then: " +
                  (", ".join(f"{s['path']} e={float(s['e']):g} at {s['cycles_to_liquefaction']:.2f}" for s in early)
                   or "none")) if done else "no finished run",
                 status(None if not done else not early)))

    # 11. SH and Rayleigh paths show phase transformation (cyclic mobility)
    sr = [s for s in runs if s["_family"] in ("sh", "rayleigh") and "phase_transformation" in s]
    pt = [s for s in sr if s.get("phase_transformation") is not None]
    rows.append(("Phase transformation (dilative turn) on SH and Rayleigh paths", "yes, cyclic mobility",
                 (f"detected on {len(pt)} of {len(sr)} SH/Rayleigh runs: " +
                  ", ".join(f"{s['path']} e={float(s['e']):g}: " +
                            (f"cycle {s['phase_transformation']['cycle']:.2f}" if s.get('phase_transformation')
                             else "none") for s in sr)) if sr else "no SH or Rayleigh run",
                 status(None if not sr else len(pt) == len(sr))))

    # 9. zero-stress state never reached
    zs = [s for s in runs if s.get("zero_stress_reached") is not None and s.get("liquefied")]
    rows.append(("Zero-stress state (p' = 0)", "never reached",
                 (f"min p' over the liquefied runs {min(s['min_p_kPa'] for s in zs):.2e} kPa; reached in "
                  f"{sum(bool(s['zero_stress_reached']) for s in zs)} of {len(zs)} runs") if zs
                 else "no run liquefied",
                 status(None if not zs else not any(s["zero_stress_reached"] for s in zs))))
    return rows


def make_plots(runs, out):
    from matplotlib.figure import Figure
    out = Path(out)
    es = sorted({float(s["e"]) for s in runs})
    fig = Figure(figsize=(10.0, 4.2), constrained_layout=True)
    axl, axr = fig.add_subplot(121), fig.add_subplot(122)
    for e in es:
        lv = sorted((s["_param"], s["rnde"]) for s in runs if float(s["e"]) == e and s["_family"] == "love"
                    and s["rnde"] is not None)
        ry = sorted((s["_param"], s["rnde"]) for s in runs if float(s["e"]) == e and s["_family"] == "rayleigh"
                    and s["rnde"] is not None)
        if lv:
            axl.plot([a for a, _ in lv], [r for _, r in lv], "o-", label=f"e = {e:g}")
        if ry:
            axr.plot([a for a, _ in ry], [r for _, r in ry], "s-", label=f"e = {e:g}")
    axl.axhspan(0.8, 1.0, color="g", alpha=0.12, label="thesis 0.8–1.0")
    axl.set_xscale("log")
    axl.set_xlabel("AR = max γ_yz / max γ_xy")
    axl.set_ylabel("RNDE = NDE / NDE(SHV)")
    axl.set_title("Love", fontsize=9)
    axr.axhline(0.5, color="g", lw=0.8, ls=":", label="thesis < 0.5 (RSN ≤ 1)")
    axr.set_xscale("symlog", linthresh=0.25)
    axr.set_xlabel("RSN = max γ_zx / max ε_z")
    axr.set_title("Rayleigh", fontsize=9)
    for ax in (axl, axr):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.savefig(out / "rnde.png", dpi=110)

    fig = Figure(figsize=(9.0, 4.0), constrained_layout=True)
    ax = fig.add_subplot(111)
    labels = sorted({s["path"] for s in runs}, key=lambda p: (FAMILY_ORDER.index(_family(p)), _param(p) or 0.0, p))
    w = 0.8 / max(len(es), 1)
    for k, e in enumerate(es):
        v = []
        for p in labels:
            s = next((x for x in runs if x["path"] == p and float(x["e"]) == e), None)
            v.append(s["eps_eqv_at_liquefaction"] if s and s.get("liquefied") else np.nan)
        ax.bar(np.arange(len(labels)) + k * w, v, width=w, label=f"e = {e:g}")
    ax.set_xticks(np.arange(len(labels)) + w * (len(es) - 1) / 2)
    ax.set_xticklabels(labels, rotation=30, fontsize=7)
    ax.set_ylabel("ε*_eqv at initial liquefaction")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    fig.savefig(out / "eqv_at_liquefaction.png", dpi=110)

    fig = Figure(figsize=(6.5, 4.5), constrained_layout=True)
    ax = fig.add_subplot(111)
    for s in runs:
        ser = s.get("_series")
        if ser is not None:
            ax.plot(ser["eps_eqv"], ser["ESRR"], lw=0.7, label=s["label"])
    ax.set_xlabel("ε*_eqv")
    ax.set_ylabel("ESRR")
    ax.legend(fontsize=6, ncol=2)
    ax.grid(alpha=0.3)
    fig.savefig(out / "esrr_vs_eqv_all.png", dpi=110)


def report(roots, out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = gather(roots)
    for s in runs:
        s["_series"] = _read_series(s["_dir"])
        s["_esrr_fluct"] = esrr_fluctuation(s["_series"], s.get("outputs_per_cycle"))
        s["_z_collapse"] = z_at_collapse_start(s["_series"])
    rows = findings(runs)
    lines = ["# Campaign 1: liquefaction under SH-, Love- and Rayleigh-wave strain paths", "",
             f"{len(runs)} run(s) from {', '.join(str(r) for r in roots)}. Stresses compression-positive. "
             "RNDE = NDE at initial liquefaction / NDE of SHV at the same e (recomputed here).", ""]
    warn = sorted({s["e_warning"] for s in runs if s.get("e_warning")})
    if warn:
        pairs = sorted({(float(x["e"]), round(float(x["e_specimen"]), 4)) for x in runs if x.get("e_warning")})
        lines += ["**Void ratio.** " + " ".join(
            f"Run(s) labelled e = {e:g} used a specimen with e = {es:.4f}." for e, es in pairs) +
            " The e column is a label there, not the specimen's density; density effects in this "
            "report are not measured.", ""]
    modes = sorted({(s.get("mode"), s.get("frequency_hz"), s.get("n_particles")) for s in runs}, key=str)
    lines += ["Settings: " + "; ".join(f"{m} mode, f = {f:g} Hz, N = {n}" for m, f, n in modes), ""]
    lines += ["## Runs", "",
              "| path | e | e specimen | stop | liquefied | cycles to liq. | ε*_eqv at liq. | NDE at liq. | RNDE | "
              "Z before / at liq. | max I (before PT) | f [Hz] | N | wall [s] |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in runs:
        lines.append(f"| {s['path']} | {float(s['e']):g} | {_fmt(s.get('e_specimen'), '{:.4f}')} | {s.get('stop_reason')} "
                     f"| {_fmt(bool(s.get('liquefied')))} | {_fmt(s.get('cycles_to_liquefaction'), '{:.2f}')} | "
                     f"{_fmt(s.get('eps_eqv_at_liquefaction'), '{:.4f}')} | {_fmt(s.get('nde_at_liquefaction'), '{:.4g}')} | "
                     f"{_fmt(s.get('rnde'), '{:.3f}')} | {_fmt(s.get('z_previous_output'), '{:.2f}')} / "
                     f"{_fmt(s.get('z_at_liquefaction'), '{:.2f}')} | "
                     f"{_fmt(s.get('max_inertial_number'), '{:.2e}')} | {_fmt(s.get('frequency_hz'), '{:g}')} | "
                     f"{s.get('n_particles')} | {_fmt(s.get('wall_time_s'), '{:.0f}')} |")
    lines += ["", "## Thesis vs this run", "", "| finding | thesis | this run | status |", "|---|---|---|---|"]
    for f, t, r, st in rows:
        lines.append(f"| {f} | {t} | {r} | {st} |")
    lines += ["", "Figures: `rnde.png` (RNDE against AR and RSN for each density), `eqv_at_liquefaction.png`, "
              "`esrr_vs_eqv_all.png`. Per-run folders hold the time series and figures.", ""]
    (out / "campaign1_report.md").write_text("\n".join(lines), encoding="utf-8")
    clean = [{k: v for k, v in s.items() if not k.startswith("_")} for s in runs]
    (out / "campaign1_report.json").write_text(json.dumps(
        {"runs": clean, "findings": [dict(finding=f, thesis=t, this_run=r, status=st) for f, t, r, st in rows]},
        indent=2, sort_keys=True), encoding="utf-8")
    if runs:
        make_plots(runs, out)
        report_extra.write(runs, out)
    write_page(out, runs, rows, roots)
    return runs, rows


def write_page(out, runs, rows, roots):
    """out/report.html: what was run, the runs, the findings (thesis beside run, marked), the
    figures and the runs' folders (studies.core.report_page)."""
    modes = sorted({(s.get("mode"), s.get("frequency_hz"), s.get("n_particles")) for s in runs}, key=str)
    b = [R.para("Liquefaction under SH-, Love- and Rayleigh-wave strain paths (thesis ch. 4). Stresses "
                "compression-positive; RNDE = NDE at initial liquefaction / NDE of SHV at the same e."),
         R.heading("What was run"),
         R.commands("yade -n -x studies/rayleigh.py", f"/usr/bin/python3 studies/rayleigh.py --report --out {out}"),
         R.para(f"{len(runs)} run(s) from {', '.join(str(r) for r in roots)}. Settings: " +
                "; ".join(f"{m} mode, f = {f:g} Hz, N = {n}" for m, f, n in modes if f is not None)),
         R.heading("Runs"),
         R.table(["path", "e", "e specimen", "liquefied", "cycles to liq.", "NDE at liq.", "RNDE", "wall (s)"],
                 [[s["path"], float(s["e"]), s.get("e_specimen"), bool(s.get("liquefied")),
                   s.get("cycles_to_liquefaction"), s.get("nde_at_liquefaction"), s.get("rnde"),
                   s.get("wall_time_s")] for s in runs]),
         R.heading("Findings: the thesis beside this run"),
         R.table(["finding", "thesis", "this run", "mark"], rows, mark_column=3),
         R.heading("Figures")]
    b += [R.figure(out / f, f) for f in ("rnde.png", "eqv_at_liquefaction.png", "esrr_vs_eqv_all.png",
                                         "p_vs_cycle_all.png", "z_vs_p_all.png")
          if (out / f).is_file()]
    rel = [(s.get("label", s["path"]), os.path.relpath(Path(s["_dir"]) / "README.md", out)) for s in runs]
    b += [R.heading("The runs' folders"), R.links(rel)]
    return R.write(out / "report.html", "Campaign 1: SH, Love and Rayleigh wave strain paths", b)


def print_findings(rows, out):
    """The findings table and the page's path, as the main command ends."""
    print("[campaign1] thesis beside this run:", flush=True)
    for f, t, r, st in rows:
        print(f"  {st:13s} {f}: {r} (thesis: {t})", flush=True)
    print(f"[campaign1] report: {Path(out) / 'report.html'}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("roots", nargs="*", default=None, help="folders to search for */summary.json")
    ap.add_argument("--out", default=None, help="report folder (default: the first root)")
    a = ap.parse_args(argv)
    roots = [Path(r) for r in (a.roots or [ROOT / "results" / "campaign1" / "quick"])]
    out = Path(a.out) if a.out else roots[0]
    runs, rows = report(roots, out)
    print(f"[summary] {len(runs)} runs -> {out / 'campaign1_report.md'}")
    print_findings(rows, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
