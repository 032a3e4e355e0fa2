"""Campaign 3 for one specimen: the cyclic stage (once, under a lock), then the reconsolidation
branches (each its own run, in OUT/<label>/branch_*/), then the campaign summary (written by
whichever process finishes the last branch of the main rate). Under yade-batch each row is a
worker that takes every J-th branch, so the branches of both specimens run in parallel."""
from __future__ import annotations

import json
from pathlib import Path

from studies.campaign2.run import shear_simulation
from studies.campaign3 import config as C3
from studies.campaign3 import cyclic, outputs
from studies.campaign3.reconsolidation import at_branch_point, run_branch, write_json
from studies.core import runner
from studies.core.filelock import FileLock, lock_path


def branch_points(stage):
    """{k: branch point} of the stage: the ends of the cycles before liquefaction, and 'liq'."""
    L = stage["cycle_of_liquefaction"]
    out = {}
    for bp in stage["branch_points"]:
        k = bp["cycle"]
        if k == "liq" or L is None or k < L:
            out[k] = bp
    return out


def select(stage, branches="all", worker=0, workers=1):
    """The branch keys to run: 'all', or a comma list of cycle numbers and 'liq'; then every
    workers-th one from worker."""
    pts = branch_points(stage)
    if branches == "all":
        keys = sorted((k for k in pts if k != "liq")) + (["liq"] if "liq" in pts else [])
    else:
        keys = []
        for tok in str(branches).split(","):
            tok = tok.strip()
            keys.append("liq" if tok == "liq" else _int(tok))
    if not (isinstance(workers, int) and workers >= 1 and isinstance(worker, int) and 0 <= worker < workers):
        raise ValueError(f"worker: must be an integer in [0, workers - 1] with workers >= 1, found {worker!r} of "
                         f"{workers!r}")
    return keys[worker::workers]


def _int(tok):
    try:
        return int(tok)
    except ValueError:
        raise ValueError(f"branches: must be 'all' or a comma list of cycle numbers and 'liq', found {tok!r}") from None


def run_one(ccfg, stage, k, out_root, rate_per_s=None, target_kPa=None, resume="auto", figures=True, quiet=False):
    bcfg = C3.branch_config(ccfg, k, rate_per_s=rate_per_s, target_kPa=target_kPa,
                            cycle_of_liquefaction=stage["cycle_of_liquefaction"],
                            cycles_run=max([b["cycle"] for b in stage["branch_points"] if b["cycle"] != "liq"] or [0]))
    bp_meta = branch_points(stage)[k]
    state, bp = cyclic.load_branch_point(bp_meta["file"], ccfg, stage["specimen_sha"])
    sim, info = shear_simulation(cyclic.shear_config(ccfg, stage["specimen"]), quiet=True)
    sim.set_state(state)
    at_branch_point(sim)
    out = cyclic.stage_dir(out_root, ccfg) / bcfg["label"]
    if not quiet:
        print(f"[campaign3 {ccfg['label']}] branch {bcfg['label']}: from sigma'_v {bp['sigma_v_kPa']:.4g} kPa, "
              f"top wall at {bcfg['rate_per_s']:g} 1/s", flush=True)
    return run_branch(ccfg, bcfg, sim, info, bp, stage["specimen_record"]["sigma_v_cube_Pa"] / 1e3, out,
                      resume=resume, figures=figures, quiet=quiet)


def run_campaign(ccfg, out_root, branches="all", rate_per_s=None, target_kPa=None, worker=0, workers=1,
                 resume="auto", figures=True, quiet=False):
    stage = cyclic.run_cyclic(ccfg, out_root, resume=resume, figures=figures, quiet=quiet)
    keys = select(stage, branches, worker, workers)
    done = []
    for k in keys:
        done.append(run_one(ccfg, stage, k, out_root, rate_per_s, target_kPa, resume, figures, quiet))
    summ = write_summary(ccfg, out_root, stage, quiet=quiet)
    return stage, done, summ


def read_timeseries(path):
    """The rows of a runner time series (its '#' header and the names line skipped)."""
    return runner.read_timeseries(path)[1]


def read_branches(root):
    """The finished branches' summaries, their split keys rederived from the time series."""
    from studies.campaign3.reconsolidation import refresh
    out = []
    for p in sorted(Path(root).glob("branch_*/summary.json")):
        ts = p.parent / "timeseries.csv"       # not kept in git for the long liquefied branches
        out.append(refresh(p.parent, read_timeseries(ts)) if ts.is_file() else json.loads(p.read_text()))
    return out


def write_summary(ccfg, out_root, stage=None, quiet=False, partial=False):
    """The campaign summary, when every main-rate branch of the stage has its summary; else None.
    partial (the --summary command): written anyway, with the branches still missing listed."""
    root = cyclic.stage_dir(out_root, ccfg)
    with FileLock(lock_path(root / "summary.json", "campaign3_summary")):
        stage = stage or json.loads((root / "cycles.json").read_text())
        pts = branch_points(stage)
        branches = read_branches(root)
        have = {b["k"] for b in branches if C3.is_main_rate(ccfg, b["rate_per_s"])}
        missing = [k for k in pts if k not in have]
        if missing and not partial:
            if not quiet:
                print(f"[campaign3 {ccfg['label']}] summary waits for branches {missing}", flush=True)
            return None
        summ = outputs.campaign_summary(ccfg, stage, branches)
        summ["wall_time_definition"] = "cyclic stage + every branch, summed (the batch's elapsed time is less)"
        summ["missing_branches"] = [str(k) for k in missing]
        write_json(root / "summary.json", summ)
        series = []
        for b in summ["branches"]:
            ts = root / C3.branch_config(ccfg, b["k"])["label"] / "timeseries.csv"
            if ts.is_file():
                series.append((b["k"], read_timeseries(ts)))
        try:
            outputs.campaign_figure(root, summ, series)
        except Exception as exc:   # a figure must not lose the summary
            print(f"[campaign3] campaign figure failed: {exc}", flush=True)
        from studies.campaign3 import report
        report.write_campaign_readme(root, summ)
        if not quiet:
            print(f"[campaign3 {ccfg['label']}] campaign summary written: {root / 'summary.json'}", flush=True)
        return summ
