"""Campaign 2's report over the runs in a folder (each OUT/<label>/summary.json): the runs table
(campaign_summary.csv, README.md), the "thesis against this run" table of every chapter-5
finding (spec/campaigns.md), each marked agrees / disagrees / not testable by a stated
measured criterion, and the comparison figures (tau-gamma of every amplitude; the frequency
study)."""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from engine_ext import atomic_io
from studies.campaign2.config import FREQUENCY_STUDY_HZ
from studies.campaign2.outputs import phase_transformation
from studies.core import report_page as R

AGREE, DISAGREE, UNTESTED = "agrees", "disagrees", "not testable"


def load_runs(out):
    """The summaries of the runs in out, with tau_stable taken again from each timeseries by the
    one definition (studies.campaign2.outputs.stable_tau), so that summaries written before a
    change of it read the same."""
    from studies.campaign2.outputs import stable_tau
    runs = []
    for p in sorted(Path(out).glob("*/summary.json")):
        s = json.loads(p.read_text())
        s["label"] = p.parent.name
        s["tau_stable_kPa"] = stable_tau(s["config"], _timeseries(out, s["label"])[0])
        runs.append(s)
    return runs


def _pick(runs, boundary="walls", programme=None, amplitude=None, frequency=None, thesis_rate=None):
    out = []
    for r in runs:
        if r["boundary"] != boundary or (programme and r["programme"] != programme):
            continue
        if amplitude is not None and abs(r["amplitude"] - amplitude) > 1e-9:
            continue
        if frequency is not None and (r["frequency_hz"] is None or abs(r["frequency_hz"] - frequency) > 1e-6):
            continue
        out.append(r)
    return out


def _timeseries(out, label):
    from studies.campaign2.measures import COL
    p = Path(out) / label / "timeseries.csv"
    from studies.core.runner import read_timeseries
    return read_timeseries(p)[1], COL


def _s(v, f="{:.3g}"):
    return "-" if v is None else f.format(v)


def mark(ok, measured, criterion):
    if ok is None:
        return UNTESTED, measured, criterion
    return (AGREE if ok else DISAGREE), measured, criterion


def conjunction(parts_ok, complete):
    """A finding made of parts: False when a measured part contradicts the thesis (even while
    another part's run is missing), True when every part is measured and agrees, otherwise None
    (not testable). parts_ok: True / False / None (not measured) per part."""
    if any(v is False for v in parts_ok):
        return False
    return True if complete and parts_ok and all(v is True for v in parts_ok) else None


# the thesis's frequency study (ch. 5) at 50 % and 100 %: liquefied?
FREQUENCY_EXPECTED = {2.0: False, 5.0: False, 10.0: True, 50.0: True}


def _cyclic_2hz(runs, A):
    """The walled cyclic run at amplitude A at the thesis's 2 Hz, or the quick mode's raised
    frequency when it is the only one (small amplitudes)."""
    rs = _pick(runs, programme="cyclic", amplitude=A)
    at2 = [r for r in rs if abs(r["frequency_hz"] - 2.0) < 1e-6]
    if at2:
        return at2[0]
    base = [r for r in rs if r["frequency_hz"] > 2.0 and not r["config"].get("over_limit")]
    return base[0] if base else None


def findings(out, runs):
    """[(finding, mark, measured, criterion)]."""
    F = []
    mono = _pick(runs, programme="monotonic")
    m = mono[0] if mono else None

    def add(text, mark):
        F.append((text,) + mark)

    if m:
        R, C = _timeseries(out, m["label"])
        g = R[:, C["gamma"]]
        gpt, first = phase_transformation(R)
        if gpt is None and first is not None:
            add("Monotonic: contractive to about 0.2 %", mark(None, f"p' rises from the first output (gamma = "
                f"{100 * first:.2g} %): phase transformation below the output interval", "gamma_PT in [0.05, 1] %"))
        else:
            add("Monotonic: contractive to about 0.2 %", mark(None if gpt is None else 0.0005 <= gpt <= 0.01,
                "p' minimum at gamma = " + ("none" if gpt is None else f"{100 * gpt:.3g} %"), "gamma_PT in [0.05, 1] %"))
        add("Monotonic: peak tau and p' at about 40 %", mark(0.25 <= m["gamma_at_peak_tau"] <= 0.55,
            f"peak tau {m['tau_peak_kPa']:.1f} kPa at {100 * m['gamma_at_peak_tau']:.0f} %; peak p' "
            f"{R[:, C['p_kPa']].max():.1f} kPa at {100 * g[int(np.argmax(R[:, C['p_kPa']]))]:.0f} %",
            "gamma at peak tau in [25, 55] %"))
        late = R[g >= 0.6]
        cv = float(np.std(late[:, C["tau_kPa"]]) / abs(np.mean(late[:, C["tau_kPa"]]))) if len(late) else float("nan")
        add("Monotonic: stable stress state from about 60 %", mark(cv < 0.1 if math.isfinite(cv) else None,
            f"tau over 60-100 %: mean {_s(m['tau_stable_kPa'], '{:.1f}')} kPa, std/mean {cv:.3f}", "std/mean of tau < 0.1"))
        add("Monotonic: mean overlap at most 1.5 %", mark(m["mean_overlap_max"] <= 0.015,
            f"max of the mean overlap {100 * m['mean_overlap_max']:.3f} % (E = {m['parameters']['young_Pa']:.3g} Pa)",
            "<= 1.5 %"))
        zb, g0, wd = m["shear_band_z_over_H"], m["shear_band_first_gamma"], m["shear_band_width_over_d"]
        zs = "none" if zb is None else f"{zb:.2f}"
        ws = "-" if wd is None else f"{wd:.1f}"
        gs = "-" if g0 is None else f"{100 * g0:.0f} %"
        add("Monotonic: Couette-like flow below about 30 %, then a band near the top wall",
            mark(zb is not None and zb > 0.6 and g0 is not None and g0 >= 0.15,
                  f"band at z/H = {zs}, width {ws} d, steady from gamma = {gs}",
                  "band z/H > 0.6, appearing at gamma >= 15 %"))
        a = R[g > 0.1, C["angle_s1_x_deg"]]
        sd = float(np.std((a - np.median(a) + 90) % 180 - 90)) if len(a) else float("nan")
        add("Monotonic: the sigma_1 direction is stable after 10 %", mark(sd < 5.0 if len(a) else None,
            f"std of the sigma_1 angle in zx over gamma > 10 %: {sd:.2f} deg (median {np.median(a):.1f} deg)",
            "std < 5 deg"))
        k = int(np.argmax(R[:, C["Phi_d"]]))
        add("Monotonic: Phi_d peaks at about 10 %, then steadies", mark(0.03 <= g[k] <= 0.25,
            f"Phi_d max {R[k, C['Phi_d']]:.3f} at {100 * g[k]:.1f} %; at 50 % {m['phi_d_at_50pct']:.3f}, at 100 % "
            f"{m['phi_d_at_100pct']:.3f}", "gamma at max Phi_d in [3, 25] %"))
        sel = g > 0.1
        ade = float(np.nanmedian(R[sel, C["angle_de1_phi1_deg"]]))
        asf = float(np.nanmedian(R[sel, C["angle_s1_phi1_deg"]]))
        add("Monotonic: (d eps)_1-Phi_1 below 10 deg, sigma_1-Phi_1 about 0 deg", mark(ade < 10 and asf < 5,
            f"medians over gamma > 10 %: {ade:.1f} deg and {asf:.1f} deg", "< 10 deg and < 5 deg"))
        add("Monotonic: f_s high below 20 %, about 0 by 20-40 %, then near 0",
            mark(m["f_s_at_10pct"] > 2 * max(m["f_s_at_50pct"], 1e-6) and m["f_s_at_100pct"] < 0.02,
                  f"f_s (cube) at 10 / 50 / 100 %: {m['f_s_at_10pct']:.3f} / {m['f_s_at_50pct']:.3f} / "
                  f"{m['f_s_at_100pct']:.3f}", "f_s(10 %) > 2 f_s(50 %), f_s(100 %) < 0.02"))
        z = R[:, C["Z"]]
        add("Monotonic: Z first drops, then follows p', then stays constant",
            mark(z.min() < z[0] and float(np.std(z[g >= 0.6])) < 0.1,
                  f"Z {z[0]:.2f} at start, min {z.min():.2f} at {100 * g[int(np.argmin(z))]:.1f} %, "
                  f"{z[-1]:.2f} at 100 % (std over 60-100 %: {np.std(z[g >= 0.6]):.3f})",
                  "min below the start, std over 60-100 % < 0.1"))
        dc = m["D_c"]
        if len(dc) >= 3:
            d0, d50, d100 = dc[0]["D_c"], min(dc, key=lambda d: abs(d["gamma"] - 0.5))["D_c"], dc[-1]["D_c"]
            add("Monotonic: D_c rises, then is constant after 50 %", mark(d100 > d0 and abs(d100 / d50 - 1) < 0.05,
                f"D_c {d0:.4f} at 0, {d50:.4f} at 50 %, {d100:.4f} at 100 %", "D_c(100) > D_c(0); |D_c(100)/D_c(50) - 1| < 5 %"))
    for A, text in ((0.001, "Cyclic 2 Hz: 0.1 % liquefies"),):
        r = _cyclic_2hz(runs, A)
        add(text, mark(None if r is None else r["liquefied"], "no run" if r is None else
            f"liquefied {r['liquefied']} at cycle {_s(r['cycles_to_liquefaction'])} ({r['frequency_hz']:.3g} Hz)",
            "p'_cube < 1 kPa"))
    for A in (0.005, 0.01):
        r = _cyclic_2hz(runs, A)
        add(f"Cyclic 2 Hz: {100 * A:g} % shows phase transformation, then liquefies",
            mark(None if r is None else (r["gamma_phase_transformation"] is not None and r["liquefied"]),
                  "no run" if r is None else f"PT at gamma {_s(r['gamma_phase_transformation'])}, liquefied "
                  f"{r['liquefied']} at cycle {_s(r['cycles_to_liquefaction'])} ({r['frequency_hz']:.3g} Hz)",
                  "a p' minimum then a rise, and p' < 1 kPa"))
    for A in (0.05, 0.10):
        r = _cyclic_2hz(runs, A)
        if r is None:
            add(f"Cyclic 2 Hz: {100 * A:g} % recovers stiffness after liquefaction, then fades", mark(None, "no run", ""))
            continue
        R, C = _timeseries(out, r["label"])
        lc = r["cycles_to_liquefaction"]
        after = R[R[:, C["cycle"]] > (lc or 1e9) + 0.5]
        pmax = [float(after[(after[:, C["cycle"]] > c) & (after[:, C["cycle"]] <= c + 1), C["p_kPa"]].max())
                for c in range(int(lc or 0) + 1, int(R[-1, C["cycle"]])) if len(after)]
        rec = bool(pmax) and max(pmax) > 5.0
        add(f"Cyclic 2 Hz: {100 * A:g} % recovers stiffness after liquefaction, then fades to complete liquefaction",
            mark(r["liquefied"] and rec, f"liquefied at cycle {_s(lc)}; p' peaks per later cycle "
                  f"{', '.join(f'{v:.1f}' for v in pmax)} kPa; stop {r['stop']} ({r['frequency_hz']:.3g} Hz)",
                  "liquefies, and p' recovers above 5 kPa in a later cycle"))
    # A finding is a conjunction: with one of its runs missing, a part measured against the thesis
    # still decides it ("disagrees"); otherwise it stays not testable.
    big = {A: _cyclic_2hz(runs, A) for A in (0.5, 1.0)}
    have_big = {A: r for A, r in big.items() if r}
    missing = [f"{100 * A:g} %" for A, r in big.items() if not r]
    gone = f"; no run at {', '.join(missing)}" if missing else ""

    if have_big:
        ts = {A: r["tau_stable_kPa"] for A, r in have_big.items()}
        mono = m["tau_stable_kPa"] if m else None
        parts = [None if t is None or mono is None else t < mono for t in ts.values()]
        if len(ts) == 2 and None not in ts.values():
            parts.append(abs(ts[0.5] / ts[1.0] - 1) < 0.25)
        add("Cyclic 50 % and 100 %: a constant tau about the same at both, below the monotonic one",
            mark(conjunction(parts, complete=not missing),
                 "tau stable " + " / ".join(f"{100 * A:g} %: {_s(t)}" for A, t in ts.items())
                 + f" kPa; monotonic {_s(mono)} kPa" + gone, "|t50/t100 - 1| < 25 % and both below the monotonic"))
        bands = {A: r["shear_band_z_over_H"] for A, r in have_big.items()}
        add("Cyclic 50 % and 100 %: a band near the top",
            mark(conjunction([None if b is None else b > 0.6 for b in bands.values()], complete=not missing),
                 "band z/H " + " / ".join(f"{100 * A:g} %: {_s(b, '{:.2f}')}" for A, b in bands.items()) + gone,
                 "z/H > 0.6 in the last cycle"))
        add("Cyclic 50 % and 100 %: Phi_d about 0.15",
            mark(conjunction([abs(r["phi_d_final"] - 0.15) < 0.05 for r in have_big.values()], complete=not missing),
                 "Phi_d final " + " / ".join(f"{100 * A:g} %: {r['phi_d_final']:.3f}" for A, r in have_big.items())
                 + gone, "within 0.05 of 0.15"))
    else:
        add("Cyclic 50 % and 100 %: constant tau, band, Phi_d 0.15", mark(None, "runs missing", ""))
    expect = FREQUENCY_EXPECTED
    for A in (0.5, 1.0):
        fs = {f: _pick(runs, programme="cyclic", amplitude=A, frequency=f) for f in FREQUENCY_STUDY_HZ}
        have = {f: v[0] for f, v in fs.items() if v}
        liq = {f: have[f]["liquefied"] for f in have}
        ok = conjunction([liq[f] == expect[f] for f in liq], complete=len(have) == len(expect))
        lacking = sorted(set(expect) - set(have))
        add(f"Frequency at {100 * A:g} %: 10 and 50 Hz liquefy, 2 and 5 Hz do not", mark(ok,
            ("liquefied: " + ", ".join(f"{f:g} Hz {liq[f]}" for f in sorted(liq)) + "; peak I at p'0: " +
             ", ".join(f"{have[f]['config']['inertial_number_at_p0']:.2g}" for f in sorted(have))
             if have else "no run") + (f"; no run at {', '.join(f'{f:g}' for f in lacking)} Hz" if lacking else ""),
            "as the thesis"))
    add("Frequency: no effect from 0.1 to 10 %", mark(None, "the frequency study here covers 50 % and 100 % only "
        "(quick mode already raises the small amplitudes' frequency)", ""))
    return F


def repose_line():
    """The material's angle of repose from the angle-of-repose scene's report (campaign-2 particles)."""
    from studies import REPO_ROOT
    p = REPO_ROOT / "results" / "angle_of_repose" / "quick" / "report.json"
    try:
        row = next(r for r in json.loads(p.read_text())["thesis_table"] if r["campaign"] == 2)
    except (OSError, ValueError, KeyError, StopIteration):
        return "Angle of repose of the material: not measured yet (`yade -n -x studies/angle_of_repose.py --campaign 2`)."
    sd = "" if row.get("seed_std") is None else f" +- {row['seed_std']:.2f}"
    return (f"Angle of repose of the material (campaign-2 particles, mu_r = {row['mu_rolling']:g}; "
            f"studies/angle_of_repose.py --campaign 2, results/angle_of_repose/): {row['project_deg']:.2f}{sd} deg over "
            f"{row['n_seeds']} seeds, thesis {row['thesis_deg']:g} deg.")


def specimen_lines(runs):
    seen, L = set(), ["## Specimens", "", "| specimen | boundary | prep friction | sigma'_v0 cube [kPa] | K0 cube | "
                      "p' cube [kPa] | e global | e cube | Z | Zm | height [mm] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    fmt = lambda v, f="{:.4g}": "-" if v is None else f.format(v)
    for r in runs:
        sp = r["specimen"]
        if sp["file"] in seen:
            continue
        seen.add(sp["file"])
        sv = sp.get("sigma_v_cube_Pa") or sp.get("sigma_v_Pa")
        L.append(f"| {Path(sp['file']).name} | {r['boundary']} | {fmt(r['config'].get('prep_mu'))} | "
                 f"{fmt(sv and sv / 1e3)} | {fmt(sp.get('K0_cube') or sp.get('K0'))} | "
                 f"{fmt((sp.get('p_cube_Pa') or sp.get('p_Pa') or 0) / 1e3)} | {fmt(sp.get('e_global') or sp.get('e'))} | "
                 f"{fmt(sp.get('e_cube'))} | {fmt(sp.get('Z'))} | {fmt(sp.get('Zm'))} | "
                 f"{fmt(sp.get('height_m') and sp['height_m'] * 1e3)} |")
    return L + ["", "Thesis: K0 about 0.49 implied (sigma'_v0 = 151.3 kPa at p' = 100 kPa, ch. 6); no e, N or size given.",
                "", repose_line(), ""]


def write_report(out, quiet=False):
    out = Path(out)
    runs = load_runs(out)
    if not runs:
        raise ValueError(f"out: no campaign-2 runs (*/summary.json) in {out}")
    keys = ("label", "boundary", "programme", "amplitude", "frequency_hz", "rate_per_s", "n_particles", "stop",
            "tau_peak_kPa", "gamma_at_peak_tau", "p_at_peak_kPa", "tau_stable_kPa", "gamma_phase_transformation",
            "shear_band_z_over_H", "shear_band_width_over_d", "phi_d_final", "f_s_final", "Z_final", "liquefied",
            "cycles_to_liquefaction", "max_inertial_number", "volume_rel_change", "energy_error_rel_max",
            "wall_time_s")
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(keys)
    for r in runs:
        w.writerow([r.get(k) for k in keys])
    atomic_io.atomic_write_text(out / "campaign_summary.csv", buf.getvalue())
    fmt = lambda v, f="{:.3g}": "-" if v is None else (f.format(v) if isinstance(v, float) else str(v))
    L = ["# Campaign 2 report (thesis ch. 5)", "", f"Runs in this folder: {len(runs)}. Generated by "
         "`yade -n -x studies/large_strain.py --report --out OUT`. Conventions: compression-positive; gamma > 0 when "
         "the bottom wall moves +x; tau = sigma_zx of the measurement cube; Z over the whole specimen.", "",
         ] + specimen_lines(runs) + [
         "## Runs", "", "| run | preparation friction | programme | A | f [Hz] | stop | tau peak [kPa] | at gamma | "
         "tau stable [kPa] | gamma_PT | band z/H, width/d | Phi_d end | liquefied (cycle) | max I | wall [s] |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        L.append(f"| {r['label']} | {fmt(r['config'].get('prep_mu'))} | {r['programme']} | {fmt(r['amplitude'])} | "
                 f"{fmt(r['frequency_hz'])} | {r['stop']} | {r['tau_peak_kPa']:.2f} | "
                 f"{100 * r['gamma_at_peak_tau']:.1f} % | {fmt(r['tau_stable_kPa'])} | "
                 f"{fmt(r['gamma_phase_transformation'])} | {fmt(r['shear_band_z_over_H'], '{:.2f}')}, "
                 f"{fmt(r['shear_band_width_over_d'], '{:.1f}')} | {r['phi_d_final']:.3f} | "
                 f"{fmt(r.get('liquefied'))} ({fmt(r.get('cycles_to_liquefaction'))}) | "
                 f"{fmt(r['max_inertial_number'])} | {r['wall_time_s']:.0f} |")
    groups = {}
    for r in runs:
        groups.setdefault(_prep_label(r), []).append(r)
    allF = {}
    for prep, rs in sorted(groups.items()):
        F = findings(out, rs)
        allF[prep] = F
        L += ["", f"## Thesis against this run: {prep}", "", "| finding (thesis ch. 5) | mark | measured | criterion |",
              "|---|---|---|---|"]
        L += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in F]
    L += boundary_lines(out, runs)
    atomic_io.atomic_write_text(out / "README.md", "\n".join(L) + "\n")
    atomic_io.atomic_write_text(out / "findings.json", json.dumps(
        {prep: [dict(finding=a, mark=b, measured=c, criterion=d) for a, b, c, d in F] for prep, F in allF.items()},
        indent=1))
    for prep, rs in groups.items():
        comparison_figure(out, rs, prep)
    write_page(out, runs, allF)
    if not quiet:
        print("\n".join(L), flush=True)
    return dict(runs=len(runs), findings=[dict(preparation=prep, finding=a, mark=b) for prep, F in allF.items()
                                          for a, b, _, _ in F])


def boundary_lines(out, runs):
    """The walled runs against the periodic cell's, programme by programme (same preparation)."""
    key = lambda r: (_prep_label(r), r["programme"], round(r["amplitude"], 9), r["frequency_hz"])
    per = {key(r): r for r in runs if r["boundary"] == "periodic"}
    L = ["", "## Boundary: walls against the periodic cell", "",
         "| programme | preparation | boundary | tau peak [kPa] | tau stable [kPa] | min p' after the first reversal "
         "[kPa] | liquefied (cycle) | Phi_d end |", "|---|---|---|---|---|---|---|---|"]
    rows = 0
    for r in runs:
        q = per.get(key(r)) if r["boundary"] == "walls" else None
        if q is None:
            continue
        for x in (r, q):
            R, C = _timeseries(out, x["label"])
            g = R[:, C["gamma"]]
            turn = int(np.argmax(np.abs(g))) if x["programme"] == "monotonic" else x["config"]["outputs_per_cycle"] // 4
            after = R[turn:turn + max(1, x["config"].get("outputs_per_cycle", 1) // 2), C["p_kPa"]]
            what = "monotonic" if x["programme"] == "monotonic" else f"{100 * x['amplitude']:g} % at {x['frequency_hz']:.3g} Hz"
            L.append(f"| {what} | {_prep_label(x)} | {x['boundary']} | {x['tau_peak_kPa']:.1f} | {_s(x['tau_stable_kPa'])} | "
                     f"{'-' if x['programme'] == 'monotonic' else f'{after.min():.1f}'} | "
                     f"{_s(x.get('liquefied'), '{}')} ({_s(x.get('cycles_to_liquefaction'))}) | {x['phi_d_final']:.3f} |")
            rows += 1
    return L if rows else []


def _prep_label(r):
    """The group a run's findings belong to: its preparation, and its E when not the mode's."""
    from studies.campaign2.config import SIZES
    c = r["config"]
    mu = c.get("prep_mu")
    s = "the thesis's preparation (friction 0.5 throughout)" if mu is None else \
        f"preparation experiment (friction {mu:g} during the pour and K0)"
    if abs(c["young_Pa"] / SIZES[c["mode"]]["young_Pa"] - 1) > 1e-12:
        s += f", E = {c['young_Pa']:.3g} Pa"
    return s


def comparison_figure(out, runs, prep):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    walls = [r for r in runs if r["boundary"] == "walls"]
    if not walls:
        return
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for r in sorted(walls, key=lambda r: (r["programme"], r["amplitude"], r["frequency_hz"] or 0)):
        R, C = _timeseries(out, r["label"])
        lab = "monotonic" if r["programme"] == "monotonic" else \
            f"{100 * r['amplitude']:g} %, {r['frequency_hz']:.3g} Hz"
        ax[0].plot(100 * R[:, C["gamma"]], R[:, C["tau_kPa"]], lw=0.6, label=lab)
        ax[1].plot(R[:, C["p_kPa"]], R[:, C["tau_kPa"]], lw=0.6)
    ax[0].set(xlabel="gamma [%]", ylabel="tau [kPa]")
    ax[1].set(xlabel="p' [kPa]", ylabel="tau [kPa]")
    ax[0].legend(fontsize=6)
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(f"campaign 2, walled specimen, {prep}")
    fig.tight_layout()
    tag = "".join(ch if ch.isalnum() or ch in ".-" else "_" for ch in prep)[:80]
    fig.savefig(out / f"all_runs_tau_{tag}.png", dpi=110)
    plt.close(fig)


def write_page(out, runs, allF):
    """out/report.html: the runs, the specimens, the findings per preparation (thesis beside
    run, marked), the figures and the runs' folders, on one page (studies.core.report_page)."""
    b = [R.para("Undrained simple shear of a walled specimen to 100 % strain (thesis ch. 5). Compression-positive; "
                "gamma > 0 when the bottom wall moves +x; tau = sigma_zx of the measurement cube."),
         R.heading("What was run"),
         R.commands("yade-batch -j 2 studies/tables/large_strain.table studies/large_strain.py",
                    f"yade -n -x studies/large_strain.py --report --out {out}"),
         R.para(f"{len(runs)} runs at E = {', '.join(sorted({format(r['config']['young_Pa'], '.3g') for r in runs}))} "
                "Pa; the quick mode's scaling (2000 spheres in a 16 mm section) is stated in each run's README."),
         R.heading("Specimens"), R.md_table(specimen_lines(runs)),
         R.heading("Runs"),
         R.table(["run", "programme", "A", "f (Hz)", "stop", "tau peak (kPa)", "liquefied", "cycles to liq.", "wall (s)"],
                 [[r["label"], r["programme"], r["amplitude"], r["frequency_hz"], r["stop"], r["tau_peak_kPa"],
                   r.get("liquefied"), r.get("cycles_to_liquefaction"), r["wall_time_s"]] for r in runs])]
    for prep, F in sorted(allF.items()):
        b += [R.heading(f"Findings: the thesis beside this run, {prep}"),
              R.table(["finding (thesis ch. 5)", "mark", "measured", "criterion"], F, mark_column=1)]
    b.append(R.heading("Figures"))
    b += [R.figure(f, f.name) for f in sorted(Path(out).glob("all_runs_tau_*.png"))]
    b += [R.heading("The runs' folders"), R.links([(r["label"], f"{r['label']}/README.md") for r in runs])]
    return R.write(Path(out) / "report.html", "Campaign 2: undrained simple shear to 100 % strain", b)

