"""Campaign tables on Slurm: one array task per yade-batch table row, the summarizer after them.

    /usr/bin/python3 -m studies.cluster.slurm submit TABLE SCRIPT [--logs DIR] [--time H:MM:SS] [--mem MB]
                                                          [--summary CMD | --no-summary] [--dry-run]
    /usr/bin/python3 -m studies.cluster.slurm status TABLE [--logs DIR]

Each task runs exactly what yade-batch runs for its row: `yade -n -j T -x SCRIPT` from the
directory of submission, with YADE_BATCH=TABLE:LINE (yade.utils.readParamsFromTable reads the
row from it) and T from the row's !THREADS column (1 without). So outputs go to the same
folders as under yade-batch. The row's log is LOGS/<description>.log (default LOGS =
results/slurm/<table name>), appended to when a task is requeued.

Preemption and time limits: Slurm sends SIGTERM, then SIGKILL after its KillWait. The study
runner takes SIGTERM at the next output: it saves the checkpoint and exits with status 143.
Tasks are submitted with --requeue, and a requeued task resumes from the checkpoint, bit for
bit (tests/test_slurm.py). `--signal=TERM@120` asks for the signal two minutes before a time
limit as well.

The campaign's report runs as a job that depends on the array (afterany); the campaign
registry (studies.core.campaigns) names it, and the row checks and estimator, per entry script. Every submission is recorded in LOGS/submission_<jobid>.json
(table SHA-256, rows, job ids); none is overwritten, and a table whose earlier submission
still has tasks pending or running is refused.
"""
from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from studies.core import campaigns

DEFAULT_TIME_S = 24 * 3600.0   # requests for rows that are not estimated
DEFAULT_MEM_MB = 2000


class SlurmError(RuntimeError):
    """Slurm is not reachable, or a submission is refused; the message says why."""


# ---- yade-batch tables -------------------------------------------------------------------

def read_table(path) -> list:
    """Rows of a yade-batch parameter table, as yade.utils.TableParamReader reads them: '#'
    comments, blank lines skipped, the first usable line the headings (a trailing '!' marks
    description columns), '=' repeats the value above. Each row: dict(line=editor line
    number, values={heading: text}, description=...)."""
    path = Path(path)
    lines = path.read_text().splitlines()
    usable = [(k + 1, ln.split("#", 1)[0].split()) for k, ln in enumerate(lines)]
    usable = [(k, parts) for k, parts in usable if parts]
    if len(usable) < 2:
        raise SlurmError(f"{path}: no rows (a table needs a heading line and at least one row)")
    head = usable[0][1]
    bang = [h[:-1] for h in head if h.endswith("!") and not h.startswith("!")]
    heads = [h[:-1] if h.endswith("!") and not h.startswith("!") else h for h in head]
    rows, prev = [], None
    for k, parts in usable[1:]:
        if len(parts) != len(heads):
            raise SlurmError(f"{path}:{k}: {len(parts)} values for {len(heads)} columns ({' '.join(heads)})")
        vals = {h: (prev[h] if v == "=" and prev else v) for h, v in zip(heads, parts)}
        if "description" in vals:
            desc = vals["description"]
        else:
            keys = bang or [h for h in heads if not h.startswith("!")]
            desc = ",".join(f"{h}={vals[h]}" for h in keys)
        rows.append(dict(line=k, values=vals, description=re.sub(r"[^A-Za-z0-9_.=,+-]", "_", desc.strip("'\""))))
        prev = vals
    names = [r["description"] for r in rows]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SlurmError(f"{path}: rows share the description(s) {dup}; their logs would collide")
    return rows


# The command line of each entry script, all derived from its PARAMS (studies.core.params):
# TABLE_DEFAULTS (the columns a row may give), table_argv (a row as options), build_parser,
# configs_of (the validated configurations the options run).


def check_row(script_name, row):
    """A row as the study would take it: its columns are ones the script reads, and its values,
    as the script's options, pass the script's own checks (its parser and configuration).
    Raises SlurmError naming the line. Returns the configurations the row would run (None for
    a script this module does not know: its rows are checked in their tasks)."""
    camp = campaigns.by_script(script_name)
    if camp is None:
        return None
    import importlib
    import math
    import types
    family = camp.scripts[script_name]
    cli = importlib.import_module(camp.cli)
    vals = {k: v for k, v in row["values"].items() if k != "description" and not k.startswith("!")}
    unknown = sorted(set(vals) - set(cli.TABLE_DEFAULTS))
    if unknown:
        raise SlurmError(f"table line {row['line']}: column(s) {unknown} are not read by {script_name}; "
                         f"allowed: {', '.join(cli.TABLE_DEFAULTS)}")
    try:
        v = {k: eval(x, dict(math.__dict__)) for k, x in vals.items()}  # as readParamsFromTable does
    except Exception as exc:
        raise SlurmError(f"table line {row['line']}: a value does not evaluate ({exc})") from None
    kw = {} if family is None else dict(family=family)
    parser = cli.build_parser(**kw)

    def refuse(msg):
        raise ValueError(msg)
    parser.error = refuse                       # a parse error is a refusal, not an exit
    try:
        args = parser.parse_args(cli.table_argv(types.SimpleNamespace(**{**cli.TABLE_DEFAULTS, **v})))
        return cli.configs_of(args, **kw)
    except (ValueError, TypeError) as exc:
        raise SlurmError(f"table line {row['line']} ({row['description']}): {script_name} would refuse it: {exc}") from None


def row_threads(row) -> int:
    t = row["values"].get("!THREADS", row["values"].get("threads", "1"))
    try:
        t = int(float(t))
    except ValueError:
        raise SlurmError(f"table line {row['line']}: !THREADS = {t!r} is not a whole number") from None
    if not 1 <= t <= 256:
        raise SlurmError(f"table line {row['line']}: !THREADS = {t} is out of range [1, 256]")
    return t


def row_wall_s(row, default_s) -> float:
    """The row's wall-clock request: its own max_wall (the run stops there with a checkpoint)
    plus 10 minutes for the specimen and the outputs, else the default."""
    try:
        w = float(row["values"].get("max_wall", 0) or 0)
    except ValueError:
        w = 0.0
    return w + 600.0 if w > 0 else default_s


# ---- Slurm ---------------------------------------------------------------------------------

def _slurm(cmd, check=True):
    exe = shutil.which(cmd[0])
    if exe is None:
        raise SlurmError(f"{cmd[0]} not found: no Slurm client here (apt-get install slurm-wlm; "
                         "scripts/slurm_local.sh starts a one-node Slurm)")
    try:
        cp = subprocess.run([exe] + list(cmd[1:]), capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        raise SlurmError(f"{' '.join(cmd)} did not answer within 60 s: is slurmctld up?") from None
    if check and cp.returncode != 0:
        raise SlurmError(f"{' '.join(cmd)} failed ({cp.returncode}): {(cp.stderr or cp.stdout).strip()[:300]}")
    return cp


def require_slurm():
    conf = os.environ.get("SLURM_CONF")
    if conf and not Path(conf).is_file():  # sinfo would retry for a minute before it says so
        raise SlurmError(f"Slurm is not reachable: SLURM_CONF = {conf} does not exist; on this machine: "
                         "bash scripts/slurm_local.sh start, then export SLURM_CONF=/tmp/dem_slurm/slurm.conf")
    cp = _slurm(["sinfo", "-h", "-o", "%P %a %D"], check=False)
    if cp.returncode != 0:
        raise SlurmError(f"Slurm is not reachable (sinfo: {(cp.stderr or cp.stdout).strip()[:200]}); "
                         "on this machine: bash scripts/slurm_local.sh start, then export SLURM_CONF")


def _hms(seconds) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def array_script(table, script, rows, logs, time_s, mem_mb, workdir) -> str:
    """The sbatch script of the array: task i runs row i."""
    threads = max(row_threads(r) for r in rows)
    q = shlex.quote
    lines = [
        "#!/bin/bash",
        f"#SBATCH --job-name={q(Path(table).stem)}",
        f"#SBATCH --array=0-{len(rows) - 1}",
        f"#SBATCH --cpus-per-task={threads}",
        f"#SBATCH --mem={int(mem_mb)}M",
        f"#SBATCH --time={_hms(time_s)}",
        f"#SBATCH --output={q(str(Path(logs) / 'slurm_%A_%a.out'))}",
        "#SBATCH --requeue",
        "#SBATCH --signal=TERM@120",
        "# written by studies/cluster/slurm.py: one task per table row, as yade-batch runs it",
        f"cd {q(str(workdir))}",
        "LINES=(" + " ".join(str(r["line"]) for r in rows) + ")",
        "NAMES=(" + " ".join(q(r["description"]) for r in rows) + ")",
        "THREADS=(" + " ".join(str(row_threads(r)) for r in rows) + ")",
        "i=$SLURM_ARRAY_TASK_ID",
        f"export YADE_BATCH={q(str(Path(table).resolve()))}:${{LINES[$i]}}",
        "export OMP_NUM_THREADS=${THREADS[$i]}",
        f"log={q(str(Path(logs)))}/${{NAMES[$i]}}.log",
        'echo "[slurm] job ${SLURM_ARRAY_JOB_ID}_${i} restart ${SLURM_RESTART_COUNT:-0} on $(hostname) at $(date -u +%FT%TZ)" >> "$log"',
        f"exec yade -n -j${{THREADS[$i]}} -x {q(str(Path(script).resolve()))} >> \"$log\" 2>&1",
    ]
    return "\n".join(lines) + "\n"


def _submissions(logs):
    return sorted(Path(logs).glob("submission_*.json"))


def _active_tasks(job_id) -> list:
    cp = _slurm(["squeue", "-h", "-r", "-j", str(job_id), "-o", "%i %T"], check=False)
    return [ln.split() for ln in cp.stdout.splitlines() if ln.strip()] if cp.returncode == 0 else []


def requests(script_name, rows, cfgs, time_s=None, mem_mb=None) -> tuple:
    """(wall s, memory MB, per-row estimates) of the array: time_s and mem_mb as given, else
    estimated per row (studies.cluster.slurm_estimate) for the campaign-1 scripts and the largest taken,
    else DEFAULT_TIME_S / DEFAULT_MEM_MB; a row's max_wall caps its time."""
    import importlib
    camp = campaigns.by_script(script_name)
    estimator = importlib.import_module(camp.estimator) if camp and camp.estimator else None
    est = []
    for r, c in zip(rows, cfgs):
        mw = float(r["values"].get("max_wall", 0) or 0) or None
        if c and estimator is not None:
            out = r["values"].get("out", "").strip("'\"") or None
            e = estimator.row_request(c, row_threads(r), out, mw)
        else:
            e = dict(time_s=row_wall_s(r, DEFAULT_TIME_S), mem_mb=DEFAULT_MEM_MB, pps_source="defaults (not a campaign-1 row)")
        est.append(dict(line=r["line"], **e))
    if time_s is not None:
        wall = max(row_wall_s(r, time_s) for r in rows)
    else:
        wall = max(e["time_s"] for e in est)
    mem = int(mem_mb) if mem_mb is not None else max(e["mem_mb"] for e in est)
    return wall, mem, est


def submit(table, script, logs=None, time_s=None, mem_mb=None, summary=None, dry_run=False,
           workdir=None) -> dict:
    table, script = Path(table), Path(script)
    if not table.is_file():
        raise SlurmError(f"table: {table} does not exist")
    if not script.is_file():
        raise SlurmError(f"script: {script} does not exist")
    rows = read_table(table)
    cfgs = []
    for r in rows:  # refuse a bad row before anything is written
        row_threads(r)
        cfgs.append(check_row(script.name, r))
    logs = Path(logs) if logs else Path("results") / "slurm" / table.stem
    workdir = Path(workdir or os.getcwd()).resolve()
    if not dry_run:
        require_slurm()
        for old in _submissions(logs):
            rec = json.loads(old.read_text())
            live = _active_tasks(rec["array_job_id"])
            if live:
                raise SlurmError(f"{table}: the submission {rec['array_job_id']} ({old}) still has {len(live)} "
                                 "task(s) pending or running; wait, or scancel it first")
    wall, mem_mb, est = requests(script.name, rows, cfgs, time_s, mem_mb)
    text = array_script(table, script, rows, logs, wall, mem_mb, workdir)
    if summary is None:
        camp = campaigns.by_script(script.name)
        summary = camp.report if camp else None
        if summary:
            out = next((r["values"].get("out", "").strip("'\"") for r in rows if r["values"].get("out")), "") or \
                camp.default_out
            summary = summary.format(out=shlex.quote(out))
    rec = dict(table=str(table.resolve()), table_sha256=hashlib.sha256(table.read_bytes()).hexdigest(),
               script=str(script.resolve()), workdir=str(workdir), logs=str(logs.resolve()),
               rows=[dict(task=i, line=r["line"], description=r["description"], threads=row_threads(r))
                     for i, r in enumerate(rows)],
               time_limit=_hms(wall), mem_mb=int(mem_mb), estimates=est, summary_command=summary or None,
               submitted_utc=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))
    if dry_run:
        rec["sbatch_script"] = text
        return rec
    logs.mkdir(parents=True, exist_ok=True)
    sb = logs / f"{table.stem}.{datetime.datetime.now().strftime('%Y%m%dT%H%M%S%f')}.sbatch"
    sb.write_text(text)
    jid = _slurm(["sbatch", "--parsable", str(sb)]).stdout.strip().split(";")[0]
    rec.update(array_job_id=jid, sbatch_file=str(sb))
    if summary:
        sj = _slurm(["sbatch", "--parsable", f"--dependency=afterany:{jid}", "--job-name", f"{table.stem}.summary",
                     "--output", str(logs / "summary_%j.out"), f"--chdir={workdir}", "--wrap", summary])
        rec["summary_job_id"] = sj.stdout.strip().split(";")[0]
    path = logs / f"submission_{jid}.json"
    path.write_text(json.dumps(rec, indent=2))
    rec["record"] = str(path)
    return rec


_CYCLE = re.compile(r"cycle\s+([0-9]+\.[0-9]+)")


def status(table, logs=None) -> list:
    """Per row of the latest submission: Slurm state (pending, running, done, failed, requeued),
    restarts, and the last cycle its log reports."""
    table = Path(table)
    logs = Path(logs) if logs else Path("results") / "slurm" / table.stem
    subs = _submissions(logs)
    if not subs:
        raise SlurmError(f"{table}: no submission recorded in {logs}")
    rec = json.loads(subs[-1].read_text())
    live = dict(_active_tasks(rec["array_job_id"]))
    out = []
    for r in rec["rows"]:
        log = Path(rec["logs"]) / f"{r['description']}.log"
        text = log.read_text(errors="replace") if log.is_file() else ""
        cycles = _CYCLE.findall(text)
        restarts = text.count("[slurm] job ") - 1 if text else 0
        st = live.get(f"{rec['array_job_id']}_{r['task']}")
        if st:
            state = st.lower()
        elif "done:" in text and "Traceback" not in text.split("[slurm] job ")[-1]:
            state = "done"
        elif text:
            state = "failed"
        else:
            state = "unknown"
        out.append(dict(task=r["task"], description=r["description"], state=state, restarts=max(restarts, 0),
                        cycles=float(cycles[-1]) if cycles else None, log=str(log)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m studies.cluster.slurm", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("submit", help="submit a table as a job array, and its summary after it")
    s.add_argument("table")
    s.add_argument("script")
    s.add_argument("--logs", default=None, help="row logs and records (default results/slurm/<table>)")
    s.add_argument("--time", default=None, help="wall time per task, H:MM:SS (default: estimated from the rows, "
                                                "studies.cluster.slurm_estimate; 24 h for other scripts)")
    s.add_argument("--mem", type=int, default=None, help="memory per task, MB (default: estimated; 2000 for other scripts)")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--summary", default=None, help="the summary command (default: the campaign's summarizer)")
    g.add_argument("--no-summary", action="store_true")
    s.add_argument("--dry-run", action="store_true", help="print the sbatch script; submit nothing")
    t = sub.add_parser("status", help="state of each row of the latest submission")
    t.add_argument("table")
    t.add_argument("--logs", default=None)
    a = ap.parse_args(argv)
    try:
        if a.cmd == "submit":
            t_s = None
            if a.time is not None:
                try:
                    h, m, sec = (int(v) for v in a.time.split(":"))
                except ValueError:
                    raise SlurmError(f"--time = {a.time!r}: expected H:MM:SS") from None
                t_s = h * 3600 + m * 60 + sec
                if not 0 < t_s:
                    raise SlurmError(f"--time = {a.time}: must be > 0")
            if a.mem is not None and not 100 <= a.mem <= 10 ** 7:
                raise SlurmError(f"--mem = {a.mem}: out of range [100, 1e7] MB")
            rec = submit(a.table, a.script, a.logs, t_s, a.mem,
                         "" if a.no_summary else a.summary, a.dry_run)
            if a.dry_run:
                print(rec.pop("sbatch_script"), end="")
            print(json.dumps({k: v for k, v in rec.items() if k != "rows"}, indent=2))
        else:
            rows = status(a.table, a.logs)
            print(f"{'task':>4}  {'state':<10} {'restarts':>8} {'cycles':>8}  description")
            for r in rows:
                cyc = f"{r['cycles']:.3f}" if r["cycles"] is not None else "-"
                print(f"{r['task']:>4}  {r['state']:<10} {r['restarts']:>8} {cyc:>8}  {r['description']}")
    except SlurmError as exc:
        print(f"studies.cluster.slurm: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
