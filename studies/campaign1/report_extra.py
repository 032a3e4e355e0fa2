"""The campaign-1 report's extra numbers and figures (studies.campaign1.report calls it), from
the runs' time series: OUT/extra.json, OUT/p_vs_cycle_all.png and OUT/z_vs_p_all.png.

- Z at the first output with p' below 10, 1 and 0.1 kPa (the thesis: liquefaction comes
  suddenly when Z nears 2; the summaries' z_previous_output is Z at the last output before
  the stop, where p' is already ~1e-3 kPa).
- The collapse: the output interval with the largest drop of log p' (p' and Z before/after),
  and the cycles from it to the 1e-3 kPa stop.
- Cycles over which p' falls from 10 kPa to 0.1 kPa and to the 1e-3 kPa stop.
- Max inertial number while p' >= 50 kPa and >= 10 kPa.
- ESRR oscillation: RMS, over the full cycles before liquefaction, of ESRR minus its
  least-squares line within each cycle (studies.campaign1.report's measure, range
  minus net change, is 0 when ESRR never decreases within a cycle).
"""
import json
from pathlib import Path

import numpy as np

from studies.campaign1.paths import PATH_KEYS as ORDER


def first_below(s, level):
    idx = np.nonzero(s["p_kPa"] < level)[0]
    idx = idx[s["cycle"][idx] > 0.25]
    return int(idx[0]) if len(idx) else None


def oscillation(s):
    c, e = s["cycle"], s["ESRR"]
    vals = []
    for k in range(int(np.floor(c[-1]))):
        m = (c >= k) & (c <= k + 1)
        if m.sum() < 8:
            continue
        fit = np.polyval(np.polyfit(c[m], e[m], 1), c[m])
        vals.append(float(np.sqrt(np.mean((e[m] - fit) ** 2))))
    return float(np.mean(vals)) if vals else None


def write(runs, out):
    """runs: the report's (with '_series'); one entry per path and e, as '<path>_e<e>'."""
    out = Path(out)
    res = {}
    series = {}
    for run in sorted(runs, key=lambda r: (float(r["e"]), ORDER.index(r["path"]) if r["path"] in ORDER else 99)):
        s = run.get("_series")
        if s is None or "ESRR" not in s:
            continue
        p = f"{run['path']}_e{float(run['e']):g}"
        series[p] = s
        r = {}
        for lev in (10.0, 1.0, 0.1):
            k = first_below(s, lev)
            r[f"Z_at_p_below_{lev:g}_kPa"] = None if k is None else float(s["Z"][k])
            r[f"cycle_at_p_below_{lev:g}_kPa"] = None if k is None else float(s["cycle"][k])
        k10, k01 = first_below(s, 10.0), first_below(s, 0.1)
        r["cycles_10_to_0.1_kPa"] = None if k10 is None or k01 is None else float(s["cycle"][k01] - s["cycle"][k10])
        r["cycles_10_kPa_to_stop"] = None if k10 is None else float(s["cycle"][-1] - s["cycle"][k10])
        pp = np.maximum(s["p_kPa"], 1e-12)
        j = int(np.argmin(np.diff(np.log10(pp))))     # the largest drop of p' over one output interval
        r["collapse"] = {"cycle": float(s["cycle"][j + 1]), "p_before_kPa": float(pp[j]),
                         "p_after_kPa": float(pp[j + 1]), "Z_before": float(s["Z"][j]), "Z_after": float(s["Z"][j + 1]),
                         "cycles_from_collapse_to_stop": float(s["cycle"][-1] - s["cycle"][j + 1])}
        r["n_decreasing_ESRR_outputs"] = int(np.sum(np.diff(s["ESRR"]) < 0))
        r["n_outputs"] = int(len(s["ESRR"]))
        r["ESRR_oscillation_rms"] = oscillation(s)
        for lev in (50.0, 10.0):   # quasi-static check before the collapse (I grows as 1/sqrt(p'))
            m = (s["p_kPa"] >= lev) & (s["cycle"] > 0)
            r[f"max_I_while_p_above_{lev:g}_kPa"] = float(np.max(s["I"][m])) if m.any() else None
        res[p] = r
    (out / "extra.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")

    from matplotlib.figure import Figure
    fig = Figure(figsize=(7.0, 4.2), constrained_layout=True)
    ax = fig.add_subplot(111)
    for p, s in series.items():
        ax.semilogy(s["cycle"], np.maximum(s["p_kPa"], 1e-6), lw=0.8, label=p)
    ax.set_xlabel("cycle")
    ax.set_ylabel("p' [kPa]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6, ncol=3)
    fig.savefig(out / "p_vs_cycle_all.png", dpi=100)

    fig = Figure(figsize=(7.0, 4.2), constrained_layout=True)
    ax = fig.add_subplot(111)
    for p, s in series.items():
        ax.semilogx(np.maximum(s["p_kPa"], 1e-6), s["Z"], lw=0.8, label=p)
    ax.axhline(2.0, color="k", lw=0.6, ls=":")
    ax.invert_xaxis()
    ax.set_xlabel("p' [kPa] (decreasing)")
    ax.set_ylabel("Z")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6, ncol=3)
    fig.savefig(out / "z_vs_p_all.png", dpi=100)
    return res
