"""Campaign 3's README of one specimen's campaign: the specimen, the cyclic stage, the C_r table
beside the thesis's table 6.1 / 6.2, the Delta e split, the rate study, and the 'thesis against
this run' table of every chapter-6 finding (spec/campaigns.md), each marked agrees, disagrees or
not testable by a stated criterion."""
from __future__ import annotations

from pathlib import Path

from engine_ext import atomic_io
from studies.campaign2.report import mark
from studies.campaign3 import config as C3
from studies.campaign3.outputs import _s, at_thesis_stress, cr_table
from studies.core import report_page as R


def _mark(ok, measured, criterion):
    """A table row's 'verdict | measured | criterion' cells (campaign 2's verdict words)."""
    return " | ".join(mark(ok, measured, criterion))


def findings(summ):
    th = summ["thesis"]
    br = [b for b in summ["branches"] if b["k"] != "liq"]
    liq = next((b for b in summ["branches"] if b["k"] == "liq"), None)
    L = summ["cycle_of_liquefaction"]
    rows = []
    rows.append(("Liquefaction (sigma'_v < 1e-3 kPa) in cycle 6 (mono) / 5 (poly)",
                 _mark(None if L is None else abs(L - th["cycle_of_liquefaction"]) <= 1,
                       f"cycle {L}" if L else f"none in {summ['cycles_run']:.0f} cycles",
                       "within one cycle")))
    rows.append((f"sigma'_v0 = {th['sigma_v0_kPa']} kPa",
                 _mark(abs(summ["sigma_v0_kPa"] / th["sigma_v0_kPa"] - 1) <= 0.1, f"{summ['sigma_v0_kPa']:.1f} kPa",
                       "within 10 %")))
    d = sorted(summ["branches"], key=lambda b: b["sigma_v_start_kPa"])
    mono = all(d[i]["delta_e"] >= d[i + 1]["delta_e"] for i in range(len(d) - 1)) if len(d) >= 2 else None
    rows.append(("The lower the residual sigma'_v, the larger Delta e",
                 _mark(mono, ", ".join(f"{b['sigma_v_start_kPa']:.3g} kPa: {b['delta_e']:.2e}" for b in d[:6])
                       or "fewer than two branches before liquefaction",
                       "Delta e non-increasing with the start stress over the branches")))
    if liq:
        lq, so = liq["delta_e_liquefied"], liq["delta_e_solidified"]
        rows.append((f"Liquefied case: the liquefied part dominates ({th['liquefied_split'][0]} against "
                     f"{th['liquefied_split'][1]})", _mark(lq > so, f"{lq:.4f} against {so:.4f}",
                                                          "liquefied > solidified")))
        rows.append(("The boundary between the parts lies below 1 kPa",
                     _mark(liq["solidified_entry_kPa"] is not None and liq["solidified_entry_kPa"] < 1.0,
                           f"{_s(liq['solidified_entry_kPa'])} kPa", "entry < 1 kPa")))
        rows.append((f"Solidified part: E_s ~ sigma'_v^{C3.THESIS_M}, entered at about {C3.THESIS_ENTRY_KPA} kPa",
                     _mark(None if liq["m_exponent"] is None else abs(liq["m_exponent"] - C3.THESIS_M) <= 0.1,
                           f"m = {_s(liq['m_exponent'], '{:.3f}')}, entry {_s(liq['solidified_entry_kPa'])} kPa",
                           "|m - 0.2| <= 0.1")))
    else:
        for f in ("Liquefied case: the liquefied part dominates", "The boundary lies below 1 kPa",
                  "Solidified part: E_s ~ sigma'_v^0.2, entered at about 0.42 kPa"):
            rows.append((f, _mark(None, "no liquefied branch", "needs a liquefied specimen")))
    z0 = summ["specimen_record"].get("Zm")
    rows.append((f"Z_m starts at {th['Zm0']}", _mark(z0 is not None and abs(z0 - th["Zm0"]) <= 0.2, _s(z0, "{:.2f}"),
                                                    "within 0.2")))
    rows.append(("Liquefaction comes at Z_m about 3.2",
                 _mark(None if not liq else abs(liq["Zm_start"] - 3.2) <= 0.3,
                       _s(liq["Zm_start"], "{:.2f}") if liq else "no liquefaction", "within 0.3")))
    if liq:
        rows.append(("In the liquefied portion Z_m is below about 3",
                     _mark(liq["Zm_start"] < 3.0, f"Zm at the start {liq['Zm_start']:.2f}", "Zm < 3 at the start")))
    ends = [b for b in summ["branches"]]
    if ends and z0:
        below = all(b["Zm_end"] < z0 for b in ends)
        rows.append(("After reconsolidation Z_m stays below its initial value",
                     _mark(below, ", ".join(f"{b['k']}: {b['Zm_end']:.2f}" for b in ends[:6]) + f" (initial {z0:.2f})",
                           "every branch's final Zm below the specimen's")))
    k0 = sorted(br + ([liq] if liq else []), key=lambda b: b["sigma_v_start_kPa"])
    if len(k0) >= 2:
        ok = k0[0]["K0_after"] < k0[-1]["K0_after"]
        rows.append(("K0 after reconsolidation is lower where the residual stress was lower",
                     _mark(ok, ", ".join(f"{b['sigma_v_start_kPa']:.3g} kPa: {b['K0_after']:.3f}" for b in k0[:6]),
                           "K0 after, lowest residual < highest residual")))
    if liq:
        rows.append(("The unstable share jumps at liquefaction, stays flat in the liquefied portion, falls in the "
                     "solidified one but ends above its initial value",
                     _mark(liq["unstable_end"] > summ["specimen_record"].get("unstable0", 0.0) and
                           liq["unstable_end"] < liq["unstable_max"],
                           f"start {liq['unstable_start']:.3f}, max {liq['unstable_max']:.3f}, end "
                           f"{liq['unstable_end']:.3f} (specimen {summ['specimen_record'].get('unstable0', 0):.3f})",
                           "end above the specimen's and below the maximum")))
    dcs = [b["D_c_start"] for b in sorted(br, key=lambda b: b["k"])]
    if len(dcs) >= 2:
        rows.append(("D_c falls with cycles", _mark(dcs[-1] < dcs[0], f"{dcs[0]:.4f} (k=1) to {dcs[-1]:.4f}",
                                                   "last branch's start below the first's")))
        up = [b["D_c_end"] - b["D_c_start"] for b in sorted(br, key=lambda b: b["k"])]
        rows.append(("Mono: D_c rises during reconsolidation, more for later k" if summ["specimen"] == "mono" else
                     "Poly: D_c may go either way during reconsolidation",
                     _mark(all(u > 0 for u in up) if summ["specimen"] == "mono" else True,
                           ", ".join(f"{u:+.4f}" for u in up[:6]), "D_c end - start > 0 on every branch (mono)")))
    if summ["specimen"] == "poly" and summ.get("Z_by_class_before_shear"):
        cl = summ["Z_by_class_before_shear"]
        inc = all(cl[i]["Z"] <= cl[i + 1]["Z"] for i in range(len(cl) - 1))
        rows.append(("Larger particles have higher Z; the 1.06-1.38 mm class sits below the overall Z",
                     _mark(inc and cl[0]["Z"] < summ["specimen_record"]["Z"],
                           ", ".join(f"{c['size_class']}: {c['Z']:.2f} ({100 * c['share']:.0f} %)" for c in cl),
                           "Z non-decreasing with size; smallest class below the overall")))
    rs = summ["rate_study"]
    if len({b["rate_per_s"] for b in rs}) >= 2:
        def spread(k):
            v = [b["delta_e"] for b in rs if b["k"] == k]
            return max(v) / min(v) - 1 if len(v) >= 2 and min(v) > 0 else None
        pre = [x for x in (spread(k) for k in {b["k"] for b in rs if b["k"] != "liq"}) if x is not None]
        post = spread("liq")
        ok = None if not pre and post is None else (all(x <= 0.2 for x in pre) and (post is None or post > 0.2))
        rows.append(("Reconsolidation rate: none significant before liquefaction; after it only below 0.1 kPa",
                     _mark(ok, "; ".join(f"k={b['k']} {b['rate_per_s']:g}/s: De {b['delta_e']:.2e}" for b in rs[:8]),
                           "Delta e within 20 % across rates before liquefaction, not after (the rate acts in the "
                           "liquefied part, below about 1 kPa)")))
    return rows


def write_campaign_readme(root, summ):
    rec = summ["specimen_record"]
    L = summ["cycle_of_liquefaction"]
    lines = [f"# Campaign 3, {summ['specimen']}disperse specimen ({summ['mode']} mode)", "",
             "Generated by `yade -n -x studies/reconsolidation.py --specimen " + summ["specimen"] + "`; the analysis is "
             "in results/campaign3/README.md. Stresses in kPa, compression-positive; e between the walls.", "",
             "## Specimen", "",
             f"- {rec.get('n_particles')} particles, height {1e3 * (rec.get('height_m') or 0):.2f} mm; sigma'_v0 "
             f"{rec['sigma_v_cube_Pa'] / 1e3:.2f} kPa (thesis {summ['thesis']['sigma_v0_kPa']}), K0 {rec['K0_cube']:.3f}, "
             f"e {rec['e_global']:.4f} (region {rec['e_cube']:.4f}), Z {rec['Z']:.3f}, Zm {rec['Zm']:.3f}, unstable "
             f"share {rec.get('unstable0', 0):.3f}"]
    if summ.get("Z_by_class_before_shear") and summ["specimen"] == "poly":
        lines += ["", "| size class | n | share | Z | unstable share |", "|---|---|---|---|---|"]
        lines += [f"| {c['size_class']} | {c['n']} | {c['share']:.3f} | {c['Z']:.3f} | {c['unstable_share']:.3f} |"
                  for c in summ["Z_by_class_before_shear"]]
    if summ.get("missing_branches"):
        lines += ["", f"**Incomplete:** the branches {', '.join(summ['missing_branches'])} have not run to their end at "
                  "the main rate (a checkpoint may be left in their folder: rerun with --branches to resume)."]
    lines += ["", "## Cyclic stage", "",
              f"- gamma = 0.1 %, {summ['config']['frequency_hz']:g} Hz: " +
              (f"liquefied (sigma'_v < 1e-3 kPa) in cycle {L}" if L else
               f"no liquefaction in {summ['cycles_run']:.0f} cycles"),
              "- sigma'_v at the end of each cycle (kPa): " + ", ".join(f"{v:.2f}" for v in summ["sv_end_of_cycle_kPa"]),
              f"- wall time: cyclic stage {summ['wall_time_cyclic_stage_s']:.0f} s, branches "
              f"{summ['wall_time_branches_s']:.0f} s (summed)", "",
              "## Recompression index beside table " + ("6.1" if summ["specimen"] == "mono" else "6.2"), "",
              cr_table(summ), "",
              "At the thesis's stresses at the start of reconsolidation (this run interpolated in log sigma'_v "
              "between its branches; the thesis's sigma'_v0 sets those stresses):", "", at_thesis_stress(summ), "",
              f"Fitted E_s ~ sigma'_v^m: m = {_s(summ['m_exponent'], '{:.3f}')} (branch {summ['m_from_branch']}), "
              f"solidified from {_s(summ['solidified_entry_kPa'])} kPa (thesis m = 0.2 from 0.42 kPa).", "",
              "## Branches", "", "| k | s'v start | Delta e | liquefied | solidified | entry (kPa) | m | K0 after | "
              "Zm start | Zm end | D_c start | D_c end | eps_v | wall (s) |", "|" + "---|" * 14]
    for b in summ["branches"]:
        lines.append(f"| {b['k']} | {b['sigma_v_start_kPa']:.4g} | {b['delta_e']:.5f} | {b['delta_e_liquefied']:.5f} | "
                     f"{b['delta_e_solidified']:.5f} | {_s(b['solidified_entry_kPa'])} | {_s(b['m_exponent'], '{:.3f}')} |"
                     f" {b['K0_after']:.3f} | {b['Zm_start']:.3f} | {b['Zm_end']:.3f} | {b['D_c_start']:.4f} | "
                     f"{b['D_c_end']:.4f} | {b['eps_v_final']:.2e} | {b['wall_time_s']:.0f} |")
    if len({b["rate_per_s"] for b in summ["rate_study"]}) >= 2:
        lines += ["", "## Rate study", "", "| k | rate (1/s) | Delta e | liquefied | solidified | C_r | entry (kPa) | "
                  "m | K0 after | wall (s) |", "|" + "---|" * 10]
        for b in summ["rate_study"]:
            lines.append(f"| {b['k']} | {b['rate_per_s']:g} | {b['delta_e']:.5f} | {b['delta_e_liquefied']:.5f} | "
                         f"{b['delta_e_solidified']:.5f} | {_s(b['C_r'])} | {_s(b['solidified_entry_kPa'])} | "
                         f"{_s(b['m_exponent'], '{:.3f}')} | {b['K0_after']:.3f} | {b['wall_time_s']:.0f} |")
    lines += ["", "## Thesis against this run (chapter 6)", "", "| finding | verdict | measured | criterion |",
              "|---|---|---|---|"]
    lines += [f"| {f} | {m} |" for f, m in findings(summ)]
    lines += ["", "Notes: " + "; ".join(summ["notes"] + [summ["config"]["rate_reading"]])]
    atomic_io.atomic_write_text(root / "README.md", "\n".join(lines) + "\n")
    write_page(root, summ)


def write_page(root, summ):
    """root/report.html: the specimen, the cyclic stage, C_r beside the thesis's table, the
    findings (marked), the figures and the branches' folders, on one page (studies.core.report_page)."""
    rec, L = summ["specimen_record"], summ["cycle_of_liquefaction"]
    th = summ["thesis"]
    b = [R.para("Reconsolidation after undrained cyclic simple shear at gamma = 0.1 % (thesis ch. 6). kPa, "
                "compression-positive; e between the walls."),
         R.heading("What was run"),
         R.commands(f"yade -n -x studies/reconsolidation.py --specimen {summ['specimen']}"),
         R.para("Notes: " + "; ".join(summ["notes"] + [summ["config"]["rate_reading"]])),
         R.heading("Specimen"),
         R.table(["", "sigma'_v0 (kPa)", "K0", "e", "Z", "Z_m", "unstable share"],
                 [["this run", rec["sigma_v_cube_Pa"] / 1e3, rec["K0_cube"], rec["e_global"], rec["Z"], rec["Zm"],
                   rec.get("unstable0")],
                  ["thesis", th["sigma_v0_kPa"], None, None, None, th["Zm0"], None]]),
         R.heading("Cyclic stage"),
         R.para((f"Liquefied in cycle {L}" if L else f"No liquefaction in {summ['cycles_run']:.0f} cycles") +
                f" (thesis: cycle {th['cycle_of_liquefaction']}). sigma'_v at the end of each cycle (kPa): " +
                ", ".join(f"{v:.2f}" for v in summ["sv_end_of_cycle_kPa"])),
         R.heading("Recompression index beside the thesis's table"), R.md_table(cr_table(summ).splitlines()),
         R.heading("Findings: the thesis beside this run"),
         R.table(["finding", "mark", "measured", "criterion"], [[f, *m.split(" | ", 2)] for f, m in findings(summ)],
                 mark_column=1),
         R.heading("Figures")]
    b += [R.figure(f, f.name) for f in sorted(Path(root).glob("*.png"))]
    b += [R.heading("The branches' folders"),
          R.links([(d.name, f"{d.name}/README.md") for d in sorted(Path(root).glob("branch_*")) if d.is_dir()])]
    return R.write(Path(root) / "report.html", f"Campaign 3, {summ['specimen']}disperse specimen ({summ['mode']} mode)",
                   b)
