"""The thesis-box study's page, results/campaign1_box/report.html, from report.json (issue 29's
report page, issue 27's data): what was run, the specimens, the findings table (thesis beside
run, each row marked), the key figures and links to the runs' folders.

The marks follow from the numbers alone, by the rules stated in each row: a claim the runs have
not yet reached (a path that has not liquefied, a bound on the wrong side) is "not testable".
"""
from __future__ import annotations

from studies.core import report_page as R

COMMANDS = ("/usr/bin/python3 -m studies.campaign1.thesis_search --size quick --e 0.79",
            "/usr/bin/python3 -m studies.campaign1.box_study delivered --size quick",
            "/usr/bin/python3 -m studies.campaign1.box_study tables --size quick",
            "yade-batch -j 2 studies/tables/campaign1_thesisbox_quick.table studies/rayleigh.py",
            "yade-batch -j 2 studies/tables/campaign1_thesisbox_quick_periodic.table studies/rayleigh.py",
            "/usr/bin/python3 -m studies.campaign1.k0_twin --size quick --label e0.79",
            "/usr/bin/python3 -m studies.campaign1.box_report")


def _cycles(r):
    """(cycles, is a lower bound): to liquefaction, or the cycles run without it."""
    return (r["cycles_to_liquefaction"], False) if r["liquefied"] else (r["cycles_run"], True)


def _txt(c, bound):
    return f"> {c:.1f}" if bound else f"{c:.1f}"


def run_where(r):
    """A run's boundary, and its seed where it is not the default specimen's."""
    return r["boundary"] + (f", seed {r['seed']}" if r.get("seed") else "")


def longest_runs(runs, key, cycles=lambda r: r["cycles_run"]):
    """{key(run): run}, the longer where a path was run twice (SHV to 100 and on to 200 cycles)."""
    out = {}
    for r in runs:
        k = key(r)
        if k not in out or cycles(r) > cycles(out[k]):
            out[k] = r
    return out


def findings(rep):
    """Rows (claim, thesis, this run, mark, rule)."""
    th = rep["thesis_cycles_e075"]
    rows = []
    for label, s in rep["specimens"].items():
        t = s.get("thesis_at_count_of") or {}
        if t.get("K0") is not None and s.get("K0_cube") is not None:
            ok = abs(s["K0_cube"] - t["K0"]) <= 0.05
            rows.append([f"K0 of the specimen ({label}), central cube", f"{t['K0']:g} at e = {t['e']:g}",
                         f"{s['K0_cube']:.3f}", "agrees" if ok else "disagrees", "within 0.05"])
    by = {}
    for (where, path), r in longest_runs(rep["runs"], lambda r: ((r["boundary"], r["size"], r["e_box"],
                                                                   r.get("seed", 0)), r["path"])).items():
        by.setdefault(where, {})[path] = r
    for (boundary, size, e, seed), paths in sorted(by.items(), key=lambda kv: str(kv[0])):
        where = f"{boundary}, {size}, e = {e:g}" + (f", seed {seed}" if seed else "")
        shv, rsn0 = paths.get("SHV"), paths.get("Rayleigh_RSN0")
        if shv and rsn0:
            (a, a_lb), (b, b_lb) = _cycles(shv), _cycles(rsn0)
            thesis = th["SHV"][0] / th["Rayleigh_RSN0"][1], th["SHV"][1] / th["Rayleigh_RSN0"][0]
            if b_lb:
                mark, ratio = "not testable", "RSN 0 not liquefied"
            else:
                ratio = f"{'> ' if a_lb else ''}{a / b:.2f}"
                mark = "agrees" if a / b >= 2.0 else ("not testable" if a_lb else "disagrees")
            rows.append([f"path dependence N_L(SHV) / N_L(RSN 0) ({where})", f"{thesis[0]:.1f}-{thesis[1]:.1f}",
                         ratio, mark, "agrees: at least 2 (the thesis's direction and order)"])
        for p in ("Rayleigh_RSN0", "Rayleigh_RSN1", "Rayleigh_RSN4", "Love_AR1", "SHV"):
            r = paths.get(p)
            if r is None:
                continue
            c, lb = _cycles(r)
            lo, hi = th[p]
            if lb:      # not liquefied after c cycles: decided only once c is past the window
                mark = "disagrees" if c > 1.25 * hi else "not testable"
            else:
                mark = "agrees" if 0.75 * lo <= c <= 1.25 * hi else "disagrees"
            rows.append([f"cycles to liquefaction, {p} ({where})", f"{lo}-{hi} (e = 0.75)", _txt(c, lb), mark,
                         "agrees: within 25 % of the thesis's window"])
        r4 = paths.get("Rayleigh_RSN4")
        if r4 and rsn0 and r4["liquefied"] and rsn0["liquefied"]:
            ratio = r4["cycles_to_liquefaction"] / rsn0["cycles_to_liquefaction"]
            lo, hi = th["Rayleigh_RSN4"][0] / th["Rayleigh_RSN0"][1], th["Rayleigh_RSN4"][1] / th["Rayleigh_RSN0"][0]
            rows.append([f"Rayleigh RSN 4 the slowest Rayleigh path: N_L(RSN 4) / N_L(RSN 0) ({where})",
                         f"{lo:.2f}-{hi:.2f}", f"{ratio:.2f}", "agrees" if 0.75 * lo <= ratio <= 1.25 * hi else "disagrees",
                         "agrees: within 25 % of the thesis's window"])
        love = paths.get("Love_AR1")
        if love and shv:
            a, b = love.get("cycle_cube_below_1kPa"), shv.get("cycle_cube_below_1kPa")
            if a is not None or b is not None:
                ok = a is not None and (b is None or a < b)
                rows.append([f"Love AR 1 before SHV, the cube's p' below 1 kPa ({where})", "60-62 against 71-73",
                             f"{_txt(a, False) if a is not None else '> ' + format(love['cycles_run'], '.1f')} against "
                             f"{_txt(b, False) if b is not None else '> ' + format(shv['cycles_run'], '.1f')}",
                             "agrees" if ok else "disagrees", "agrees: Love AR 1 first"])
        rsn = [paths[p] for p in ("Rayleigh_RSN0", "Rayleigh_RSN0.25", "Rayleigh_RSN1") if p in paths]
        if rsn and shv:
            vals = [r["rnde_nominal"] for r in rsn if r["rnde_nominal"] is not None]
            upper = any((r.get("rnde_kind") or "").startswith("upper") for r in rsn)
            if vals:
                v = max(vals)
                mark = "agrees" if v < 0.5 else ("not testable" if upper else "disagrees")
                rows.append([f"RNDE of Rayleigh RSN <= 1, nominal ({where})", "< 0.5",
                             f"{'<= ' if upper else ''}{v:.2f}", mark,
                             "agrees below 0.5; an upper bound above it (SHV not liquefied) is not testable"])
    return rows


def blocks(rep, out_dir):
    b = [R.para("Chapter 4's path dependence, in the thesis's own specimen made the thesis's way (section 4.3.2) in "
                "its box of six frictionless walls, beside a periodic twin. Compression-positive, kPa; NDE = W / p'0 "
                "(Eq. 2.2). The numbers are those of report.json beside this page; the discussion is README.md."),
         R.heading("What was run"),
         R.para("Quick size: a 5 mm box (12.5 d, an eighth of the thesis's 10 mm box, the count scaled by volume), "
                "240 Hz, up to 100 cycles; reference size: the thesis's 10 mm box and counts."),
         R.commands(*COMMANDS), R.heading("Specimens")]
    cols = ["specimen", "n", "edge (mm)", "mu_r,c", "e box", "e cube", "e wall layers", "p' cube (kPa)", "K0 cube",
            "Z cube", "Zm cube"]
    b.append(R.table(cols, [[k, s["n"], s["box_edge_m"] * 1e3, s["mu_rolling_compaction"], s["e_box"], s["e_cube"],
                             s["e_wall_layers"], s["p_cube_kPa"], s["K0_cube"], s["Z_cube"], s["Zm_cube"]]
                            for k, s in rep["specimens"].items()]))
    b += [R.heading("Findings: the thesis beside this run"),
          R.table(["claim", "thesis", "this run", "mark", "rule"], findings(rep), mark_column=3),
          R.heading("Runs")]
    b.append(R.table(["boundary", "size", "e", "path", "liquefied", "cycles", "RNDE nominal", "RNDE delivered",
                      "RNDE dissipation"],
                     [[run_where(r), r["size"], r["e_box"], r["path"], r["liquefied"], _txt(*_cycles(r)),
                       r["rnde_nominal"], r["rnde_delivered"], r["rnde_dissipation"]] for r in rep["runs"]]))
    b.append(R.heading("Key figures"))
    b += [R.figure(out_dir / f, f) for f in rep.get("figures", [])]
    b += [R.heading("The runs' folders"),
          R.links([(f"{run_where(r)} {r['path']} e = {r['e_box']:g}", f"{r['dir']}/README.md") for r in rep["runs"]])]
    return b


def write(rep, out_dir):
    return R.write(out_dir / "report.html", "Campaign 1 in the thesis's own box (issue 27)", blocks(rep, out_dir))
