"""The report page (studies.core.report_page) in a real browser: Debian's chromium, headless, loads
the page, its self-check records errors and each figure's size, and a screenshot is drawn."""
import html
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from studies.core import report_page as R

CHROMIUM = shutil.which("chromium")


def _figure(path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1, 2], [100, 60, 0], "o-")
    ax.set(xlabel="cycle", ylabel="p' (kPa)")
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def _browser(page, tmp_path, *args):
    assert CHROMIUM, "chromium is missing: bash scripts/setup.sh installs it"
    r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                        "--disable-dev-shm-usage",
                        f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=5000", *args,
                        page.as_uri()], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def _self_check(page, tmp_path):
    dom = _browser(page, tmp_path, "--dump-dom")
    m = re.search(r'<pre id="selfcheck">(.*?)</pre>', dom, re.S)
    assert m and m.group(1).strip(), "the page's self-check did not run"
    return json.loads(html.unescape(m.group(1)))


def _page(tmp_path, figures):
    blocks = [R.heading("Findings"), R.para("Thesis beside this run."),
              R.table(["claim", "thesis", "this run", "mark"], [["K0 at e = 0.79", 0.54, 0.530, "agrees"],
                                                                ["Rayleigh cycles", "12-14", 42.4, "disagrees"]],
                      mark_column=3),
              R.commands("yade -n -x studies/rayleigh.py")]
    blocks += [R.figure(f, "p' against cycles") for f in figures]
    blocks.append(R.links([("a run", "runs/x/README.md")]))
    return R.write(tmp_path / "report.html", "A test report", blocks)


def test_page_loads_without_errors_and_draws_every_figure(tmp_path):
    figs = [_figure(tmp_path / "a.png"), _figure(tmp_path / "b.png")]
    page = _page(tmp_path, figs)
    chk = _self_check(page, tmp_path)
    assert chk["title"] == "A test report" and chk["errors"] == []
    assert len(chk["figures"]) == 2
    for f in chk["figures"]:
        assert f["complete"] and f["natural_w"] == 320 and f["natural_h"] == 240    # 4 x 3 in at 80 dpi
        assert f["w"] > 0 and f["h"] > 0
    shot = tmp_path / "shot.png"
    _browser(page, tmp_path, f"--screenshot={shot}", "--window-size=1000,1400")
    import matplotlib.image as mpimg
    img = mpimg.imread(shot)
    assert img.shape[0] == 1400 and img.shape[1] == 1000
    assert float(np.std(img[..., :3])) > 0.01          # something is drawn, not a blank page


def test_self_check_reports_a_missing_figure(tmp_path):
    page = _page(tmp_path, [tmp_path / "absent.png"])
    chk = _self_check(page, tmp_path)
    f = chk["figures"][0]
    assert f["natural_w"] == 0 and (chk["errors"] or not f["complete"] or f["w"] == 0)


def test_a_findings_mark_outside_the_three_is_refused():
    with pytest.raises(ValueError, match="agrees, disagrees, not testable"):
        R.table(["claim", "mark"], [["x", "maybe"]], mark_column=1)


def test_the_thesis_box_page_from_its_committed_report(tmp_path):
    """results/campaign1_box/report.json, as committed, makes a page whose every figure loads and
    whose findings rows are each marked."""
    from studies import REPO_ROOT
    from studies.campaign1 import box_page
    out = REPO_ROOT / "results" / "campaign1_box"
    rep = json.loads((out / "report.json").read_text())
    rows = box_page.findings(rep)
    assert rows and all(r[3] in R.MARKS for r in rows)
    page = R.write(tmp_path / "report.html", "thesis box", box_page.blocks(rep, out))
    chk = _self_check(page, tmp_path)
    assert chk["errors"] == [] and len(chk["figures"]) == len(rep["figures"]) >= 3
    assert all(f["natural_w"] > 0 and f["w"] > 0 and f["h"] > 0 for f in chk["figures"])


def test_campaign2_page_from_its_committed_runs(tmp_path):
    """Campaign 2's report, rewritten in a temporary folder from the committed runs' summaries and
    time series, writes report.html: every finding marked, every figure drawn, no errors."""
    import shutil as sh
    from studies import REPO_ROOT
    from studies.campaign2 import report
    src = REPO_ROOT / "results" / "campaign2" / "quick_E1e8"
    for s in src.glob("*/summary.json"):
        d = tmp_path / "c2" / s.parent.name
        d.mkdir(parents=True)
        for f in ("summary.json", "timeseries.csv"):
            if (s.parent / f).is_file():
                sh.copy(s.parent / f, d / f)
    out = report.write_report(tmp_path / "c2", quiet=True)
    assert {f["mark"] for f in out["findings"]} <= set(R.MARKS)
    chk = _self_check(tmp_path / "c2" / "report.html", tmp_path)
    assert chk["errors"] == [] and len(chk["figures"]) >= 1
    assert all(f["natural_w"] > 0 and f["w"] > 0 for f in chk["figures"])


def test_campaign3_page_from_its_committed_summary(tmp_path):
    """Campaign 3's page from the committed mono campaign's summary and figure: every finding
    marked, the figure drawn, no errors."""
    import shutil as sh
    from studies import REPO_ROOT
    from studies.campaign3 import report
    src = REPO_ROOT / "results" / "campaign3" / "quick_pourE1e8" / "mono_prepmu0.2"
    for f in list(src.glob("*.png")) + [src / "summary.json"]:
        sh.copy(f, tmp_path / f.name)
    page = report.write_page(tmp_path, json.loads((tmp_path / "summary.json").read_text()))
    chk = _self_check(page, tmp_path)
    assert chk["errors"] == [] and len(chk["figures"]) == len(list(src.glob("*.png"))) >= 1
    assert all(f["natural_w"] > 0 and f["w"] > 0 for f in chk["figures"])
    assert 'class="mark"' in page.read_text()


def test_campaign1_report_command_from_the_committed_runs(tmp_path):
    """`studies/rayleigh.py --report --out DIR` on a copy of the committed quick e = 0.79 runs:
    exit 0, the findings printed with the page's path, and the page draws every figure."""
    import shutil as sh
    import sys
    from studies import REPO_ROOT
    src = REPO_ROOT / "results" / "campaign1_quick_e0.79" / "runs"
    for d in src.iterdir():
        (tmp_path / "c1" / d.name).mkdir(parents=True)
        for f in ("summary.json", "timeseries.csv"):
            sh.copy(d / f, tmp_path / "c1" / d.name / f)
    r = subprocess.run([sys.executable, str(REPO_ROOT / "studies" / "rayleigh.py"), "--report", "--out",
                        str(tmp_path / "c1")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "thesis beside this run" in r.stdout and str(tmp_path / "c1" / "report.html") in r.stdout
    assert any(w in r.stdout for w in ("agrees", "disagrees"))
    chk = _self_check(tmp_path / "c1" / "report.html", tmp_path)
    assert chk["errors"] == [] and len(chk["figures"]) == 5
    assert all(f["natural_w"] > 0 and f["w"] > 0 for f in chk["figures"])
    r = subprocess.run([sys.executable, str(REPO_ROOT / "studies" / "rayleigh.py"), "--report", "--out",
                        str(tmp_path / "empty")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no campaign-1 runs" in r.stderr


def test_angle_of_repose_page_from_its_committed_runs(tmp_path):
    """The angle-of-repose report from the committed quick runs (summaries only) in a temporary
    folder: report.json beside report.html, every finding marked by its stated rule, the figure
    drawn, no errors."""
    import shutil as sh
    from studies import REPO_ROOT
    from studies.repose import report
    src = REPO_ROOT / "results" / "angle_of_repose" / "quick"
    for d in src.iterdir():
        if (d / "summary.json").is_file():
            (tmp_path / d.name).mkdir()
            sh.copy(d / "summary.json", tmp_path / d.name / "summary.json")
    rep = report.write_report(tmp_path, quiet=True)
    assert json.loads((tmp_path / "report.json").read_text())["thesis_table"] == json.loads(json.dumps(
        rep["thesis_table"]))
    marks = [report.finding_mark(r) for r in rep["thesis_table"]]
    for r, m in zip(rep["thesis_table"], marks):
        if r["n_seeds"] >= 2:
            assert (m == "agrees") == (abs(r["difference_deg"]) <= 2 * r["seed_std"])
        else:
            assert m == "not testable"
    page = tmp_path / "report.html"
    chk = _self_check(page, tmp_path)
    assert chk["errors"] == [] and len(chk["figures"]) == 1
    assert all(f["natural_w"] > 0 and f["w"] > 0 for f in chk["figures"])
    assert page.read_text().count('class="mark"') == len(marks)
