"""Campaign tables on a real Slurm (studies.cluster.slurm): a one-node Slurm is started on this machine
by scripts/slurm_local.sh (munge, slurmctld, slurmd). A two-row tiny campaign-1 table is
submitted as a job array with its summary job; one task is requeued mid-run (Slurm sends it
SIGTERM), resumes from its checkpoint and ends bitwise equal to an uninterrupted run.
Skipped, with the reason, where Slurm cannot start."""
import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from studies.cluster import slurm

ROOT = Path(__file__).resolve().parents[1]
TABLE = """# tiny campaign 1 for tests/test_slurm.py
description  path   e     mode     cycles  n    ramp_cycles  out      cache    !THREADS
SHH_tiny     'SHH'  0.79  'quick'  6       400  1            '{out}'  '{cache}'  1
SHV_tiny     'SHV'  0.79  'quick'  2       400  1            '{out}'  '{cache}'  1
"""


@pytest.fixture(scope="module")
def local_slurm(tmp_path_factory):
    d = tmp_path_factory.mktemp("slurm")
    conf = Path(os.environ.get("DEM_SLURM_DIR", "/tmp/dem_slurm")) / "slurm.conf"
    env = dict(os.environ, SLURM_CONF=str(conf))
    was_up = subprocess.run(["sinfo", "-h"], env=env, capture_output=True).returncode == 0 if \
        subprocess.run(["which", "sinfo"], capture_output=True).returncode == 0 else False
    cp = subprocess.run(["bash", str(ROOT / "scripts" / "slurm_local.sh"), "start"], capture_output=True, text=True,
                        env=env, timeout=120)
    if cp.returncode != 0:
        pytest.skip(f"Slurm could not start here: {cp.stderr.strip() or cp.stdout.strip()}")
    old = os.environ.get("SLURM_CONF")
    os.environ["SLURM_CONF"] = str(conf)
    yield d
    if old is None:
        os.environ.pop("SLURM_CONF", None)
    else:
        os.environ["SLURM_CONF"] = old
    if not was_up:
        subprocess.run(["bash", str(ROOT / "scripts" / "slurm_local.sh"), "stop"], env=env)


def _wait(pred, timeout_s, what):
    t0 = time.time()
    while time.time() - t0 < timeout_s:
        if pred():
            return
        time.sleep(0.5)
    pytest.fail(f"timed out after {timeout_s} s waiting for {what}")


def _data_rows(csv):
    return [ln for ln in Path(csv).read_text().splitlines() if not ln.startswith("#")]


def test_table_on_slurm_with_a_requeued_task_resumes_bitwise(local_slurm, monkeypatch):
    """Submit 2 rows + summary; requeue row 0 once it has passed cycle 2: it saves its
    checkpoint on SIGTERM, restarts, resumes, and its time series and final state equal an
    uninterrupted run's bit for bit; status says done for both (1 restart for row 0); the
    summarizer ran after the array. A second submission while tasks run is refused."""
    d = local_slurm
    monkeypatch.chdir(ROOT)
    cache = d / "cache"
    table = d / "tiny.table"
    table.write_text(TABLE.format(out=d / "out", cache=cache))
    ref_table = d / "ref.table"
    ref_table.write_text(TABLE.format(out=d / "ref", cache=cache))
    # the uninterrupted run of row 0 (it also makes the specimen both rows share)
    subprocess.run(["yade", "-n", "-j1", "-x", str(ROOT / "studies" / "rayleigh.py")], check=True, timeout=300,
                   env=dict(os.environ, YADE_BATCH=f"{ref_table}:3", OMP_NUM_THREADS="1"),
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    logs = d / "logs"
    rec = slurm.submit(table, ROOT / "studies" / "rayleigh.py", logs=logs, time_s=1200, mem_mb=1500)
    jid = rec["array_job_id"]
    with pytest.raises(slurm.SlurmError, match="still has"):
        slurm.submit(table, ROOT / "studies" / "rayleigh.py", logs=logs, time_s=1200, mem_mb=1500)
    log0 = logs / "SHH_tiny.log"
    _wait(lambda: log0.exists() and "cycle   2.000" in log0.read_text(), 240, "row 0 to pass cycle 2")
    subprocess.run(["scontrol", "requeue", f"{jid}_0"], check=True)
    _wait(lambda: "SIGTERM: checkpoint kept" in log0.read_text(), 120, "row 0 to checkpoint on SIGTERM")
    # Slurm holds a requeued task back for a while (BeginTime); release it once it is pending again.
    _wait(lambda: subprocess.run(["squeue", "-h", "-j", f"{jid}_0", "-o", "%T"], capture_output=True,
                                 text=True).stdout.strip() == "PENDING", 120, "the requeued task to be pending")
    subprocess.run(["scontrol", "update", f"jobid={jid}_0", "StartTime=now"], check=True)
    ids = {jid, rec["summary_job_id"]}
    _wait(lambda: not any(ln.split()[0].split("_")[0] in ids for ln in subprocess.run(
        ["squeue", "-h", "-o", "%i"], capture_output=True, text=True).stdout.split("\n") if ln.strip()),
        300, "the array and the summary job to end")
    text = log0.read_text()
    assert "resuming from checkpoint" in text and "done:" in text
    st = {r["description"]: r for r in slurm.status(table, logs)}
    assert st["SHH_tiny"]["state"] == "done" and st["SHH_tiny"]["restarts"] == 1
    assert st["SHV_tiny"]["state"] == "done" and st["SHV_tiny"]["restarts"] == 0
    run, ref = d / "out" / "SHH_e0.79_thesisbox", d / "ref" / "SHH_e0.79_thesisbox"   # the default e basis
    assert _data_rows(run / "timeseries.csv") == _data_rows(ref / "timeseries.csv")
    a, b = np.load(run / "final_state.npz"), np.load(ref / "final_state.npz")
    assert all(np.array_equal(a[k], b[k]) for k in a.files if k != "__meta__")
    assert (d / "out" / "campaign1_report.md").is_file()      # the summarizer ran, after the array
    assert json.loads(Path(rec["record"]).read_text())["array_job_id"] == jid


def test_bad_submissions_are_refused_with_the_reason(tmp_path, monkeypatch):
    """No Slurm reachable, a table row with a missing value, a bad !THREADS, a row the study
    would refuse (an unknown path; a column it does not read; for campaigns 2 and 3 and the
    repose scene a value out of range and an unknown column), a missing script: each a
    SlurmError naming it; nothing is written for a refused table."""
    t = tmp_path / "t.table"
    t.write_text("description a\nx 1\ny\n")
    with pytest.raises(slurm.SlurmError, match=r"t.table:3: 1 values for 2 columns"):
        slurm.read_table(t)
    t.write_text("description a !THREADS\nx 1 0\n")
    with pytest.raises(slurm.SlurmError, match=r"!THREADS = 0 is out of range"):
        slurm.submit(t, ROOT / "studies" / "rayleigh.py", logs=tmp_path / "logs", dry_run=True)
    t.write_text("description path e mode cycles\nbad 'XYZ' 0.79 'quick' 5\n")
    with pytest.raises(slurm.SlurmError, match=r"table line 2 \(bad\): rayleigh.py would refuse it: unknown path"):
        slurm.submit(t, ROOT / "studies" / "rayleigh.py", logs=tmp_path / "logs", dry_run=True)
    t.write_text("description path e mode cyclez\nbad 'SHH' 0.79 'quick' 5\n")
    with pytest.raises(slurm.SlurmError, match=r"\['cyclez'\] are not read by rayleigh.py"):
        slurm.submit(t, ROOT / "studies" / "rayleigh.py", logs=tmp_path / "logs", dry_run=True)
    for script, row, why in (("large_strain.py", "programme amplitude_pct\nbad 'cyclic' 500", r"amplitude: must be in"),
                             ("reconsolidation.py", "specimen rate\nbad 'mono' -1", r"rate: must be > 0"),
                             ("angle_of_repose.py", "campaign n\nbad 7 100", r"campaign: must be 1, 2 or 3"),
                             ("large_strain.py", "programmez\nbad 1", r"\['programmez'\] are not read")):
        t.write_text("description " + row + "\n")      # campaigns 2, 3 and the repose scene: their own checks
        with pytest.raises(slurm.SlurmError, match=why):
            slurm.submit(t, ROOT / "studies" / script, logs=tmp_path / "logs", dry_run=True)
    with pytest.raises(slurm.SlurmError, match="script"):
        slurm.submit(t, tmp_path / "none.py", logs=tmp_path / "logs", dry_run=True)
    t.write_text("description path e mode cycles\nok 'SHH' 0.79 'quick' 5\n")
    monkeypatch.setenv("SLURM_CONF", str(tmp_path / "no_such_slurm.conf"))
    with pytest.raises(slurm.SlurmError, match="not reachable|not found"):
        slurm.submit(t, ROOT / "studies" / "rayleigh.py", logs=tmp_path / "logs2")
    assert not (tmp_path / "logs2").exists()
    rec = slurm.submit(t, ROOT / "studies" / "rayleigh.py", logs=tmp_path / "logs3", dry_run=True)
    assert "#SBATCH --array=0-0" in rec["sbatch_script"] and "YADE_BATCH=" in rec["sbatch_script"]


def test_requests_are_estimated_from_a_measured_run(tmp_path, monkeypatch):
    """No --time or --mem: the request of a campaign-1 row comes from the throughput an earlier run
    in the row's out folder measured (studies.cluster.slurm_estimate). The estimated steps are the run's
    own (dt from Eq. 3.23 re-derived, within 1e-9), and the time asked for covers the measured run
    of the same row with the margin: measured <= request <= 2 x measured + 15 min + rounding.
    Needs no Slurm (a dry run). The estimator also searches the repository's results/campaign1,
    which holds whatever this machine has run; it is pointed at an empty repository here, so that
    the row's own run is the only measurement."""
    from studies.cluster import slurm_estimate
    from studies.campaign1.config import run_config
    monkeypatch.setattr(slurm_estimate, "ROOT", tmp_path / "empty_repo")
    from studies.campaign1.run import run_path
    out, cache = tmp_path / "out", tmp_path / "cache"
    s = run_path(run_config("SHH", 0.79, n=400, cycles=0.5, cache_dir=str(cache)), out, figures=False, quiet=True)
    table = tmp_path / "one.table"
    table.write_text("description  path  e  mode  cycles  n  out  cache  !THREADS\n"
                     f"SHH_one  'SHH'  0.79  'quick'  0.5  400  '{out}'  '{cache}'  1\n")
    rec = slurm.submit(table, ROOT / "studies" / "rayleigh.py", logs=tmp_path / "logs", dry_run=True)
    est = rec["estimates"][0]
    assert est["pps_source"] == str(out / s["label"] / "summary.json")
    assert abs(est["steps"] / s["steps"] - 1) < 1e-9 * s["steps"] + 1.0 / s["steps"], (est["steps"], s["steps"])
    assert s["wall_time_s"] <= est["time_s"] <= 2 * s["wall_time_s"] + 900 + 60, (s["wall_time_s"], est["time_s"])
    assert rec["mem_mb"] >= 450 and f"--mem={rec['mem_mb']}M" in rec["sbatch_script"]
