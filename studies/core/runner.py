"""The generic run loop of a study, written once: output schedule, CSV time series with a
unit and a meaning per column, exact checkpoint/resume, wall-clock stop, progress line and
the hooks that write a campaign's summary, figures and README.

A campaign gives a `Study` (its columns, its measures, its controller, what it keeps between
outputs and what it writes at the end); `run(sim, study, outdir, ...)` drives the engine:

    output k (k = 1, 2, ...) is taken at step round(k * interval_s / dt_s), the engine
    stopping earlier when its controller says so (liquefaction, a strain target, ...), or
    the study after an output (`Study.stop_reason`: a heap at rest, ...);
    every `checkpoint_every` outputs (and after `checkpoint_wall_s` of wall time) the
    engine state, the rows so far and the study's own state go atomically to
    OUT/checkpoint.npz (engine_ext.state_io); a rerun resumes from it bit for bit, a
    checkpoint of another configuration is refused; max_wall_s stops with a checkpoint.
    SIGTERM (a scheduler's preemption or time limit, before its SIGKILL) is taken at the next
    output: the checkpoint is saved, the study writes what it has, and the process exits with
    status 143, so a requeued job resumes where it stopped, bit for bit.

Files: OUT/timeseries.csv (`#` header lines: title, conventions, the study's lines, one line
per column `name [unit]: meaning`; then the column names and one row per output),
OUT/final_state.npz (the engine state at the end, state_io format; not after a wall-clock
stop), plus whatever the study's `finish` writes. Every stress and normal strain written is
compression-positive (the engine's convention).
"""
from __future__ import annotations

import dataclasses
import json
import math
import signal
import threading
import time
from pathlib import Path
from typing import List, Optional, Sequence

import numpy as np

from engine_ext import state_io
from engine_ext.atomic_io import atomic_write_text

CHECKPOINT_VERSION = 2     # 2: engine_ext.state_io file (1 was campaign 1's own npz layout)
CONVENTIONS = ("units SI unless the column name says kPa; stresses and normal strains COMPRESSION-POSITIVE;",
               "shear strains gamma = displacement-gradient components (docs/CONVENTIONS.md).")
RESUME_MODES = ("auto", "always", "never")
TERMINATED_EXIT_STATUS = 128 + signal.SIGTERM   # what a shell reports for a SIGTERM death


@dataclasses.dataclass(frozen=True)
class Column:
    name: str
    unit: str
    meaning: str


def column_index(columns: Sequence[Column]) -> dict:
    return {c.name: k for k, c in enumerate(columns)}


def csv_header(title: str, columns: Sequence[Column], lines: Sequence[str] = (),
               conventions: Sequence[str] = CONVENTIONS) -> str:
    out = ["# " + title] + ["# " + c for c in conventions] + ["# " + ln for ln in lines]
    out.append("# columns (name [unit]: meaning):")
    out += [f"#   {c.name} [{c.unit}]: {c.meaning}" for c in columns]
    out.append(",".join(c.name for c in columns))
    return "\n".join(out) + "\n"


def format_row(row) -> str:
    return ",".join(repr(float(x)) for x in row)


def read_timeseries(path):
    """(names, rows) of a time series written by run(): the '#' header skipped, the names line,
    then one row per output as an (n, len(names)) float array (n may be 0). The one reader of
    the format format_row and csv_header write."""
    lines = [ln for ln in Path(path).read_text().splitlines() if ln and not ln.startswith("#")]
    if not lines:
        raise ValueError(f"{path}: no names line (not a runner time series)")
    names = lines[0].split(",")
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]], dtype=float)
    return names, rows.reshape(len(lines) - 1, len(names))


def read_columns(path) -> dict:
    """{name: column array} of a runner time series (read_timeseries)."""
    names, rows = read_timeseries(path)
    return {n: rows[:, k] for k, n in enumerate(names)}


def hms(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600:d}:{(s // 60) % 60:02d}:{s % 60:02d}"


class Study:
    """What a campaign gives the runner. Override the methods; the defaults do nothing."""

    label = "run"
    title = "time series"
    columns: Sequence[Column] = ()

    def identity(self) -> str:
        """A digest of everything that decides the numbers (a checkpoint of another is refused)."""
        raise NotImplementedError

    def header_lines(self, sim) -> List[str]:
        return []

    def start(self, sim) -> None:
        """A fresh run: remember what the measures need (reference cell, initial stress, ...)."""

    def state(self) -> dict:
        """The study's own state between outputs (JSON-able), stored in the checkpoint."""
        return {}

    def restore(self, state: dict) -> None:
        """Inverse of state(), on resume."""

    def set_controller(self, sim) -> None:
        """Set the engine's controller (strain path, servo, ...) after start or restore."""

    def measure(self, sim) -> List[float]:
        raise NotImplementedError

    def after_output(self, sim, k: int, rows: list, stop: str) -> None:
        """Called after output k was measured (k = 0 is the state before loading)."""

    def stop_reason(self, sim, k: int, rows: list) -> Optional[str]:
        """A reason to end the run after output k that the engine cannot see (a heap at rest,
        a phase programme done), or None to go on. Called after after_output."""
        return None

    def progress(self, sim, row) -> str:
        return f"t = {float(sim.time_s):.6g} s"

    def finish(self, outdir: Path, result: "RunResult") -> dict:
        """Write the summary, figures and README; return the summary."""
        return {}


@dataclasses.dataclass
class RunResult:
    sim: object
    rows: list
    stop: str
    outputs: int
    wall_time_s: float               # the run's own wall time, over all its resumed parts
    resumed_from: Optional[dict]     # {k, t_s, step} of the checkpoint a resumed run started from
    checkpoint_kept: bool
    summary: Optional[dict] = None   # what the study's finish returned


@dataclasses.dataclass(frozen=True)
class Schedule:
    """interval_s: simulated time between outputs; max_outputs: outputs before the limit
    `limit_reason` ('max_cycles', 'max_time', ...); checkpoint every `checkpoint_every`
    outputs and after `checkpoint_wall_s` of wall time; max_wall_s: stop with a checkpoint;
    progress_interval_s: simulated time between progress lines."""
    interval_s: float
    max_outputs: int
    limit_reason: str
    checkpoint_every: int = 1
    checkpoint_wall_s: float = 600.0
    max_wall_s: Optional[float] = None
    progress_interval_s: Optional[float] = None

    def __post_init__(self):
        if not (math.isfinite(self.interval_s) and self.interval_s > 0):
            raise ValueError(f"output interval must be a finite number > 0 s, got {self.interval_s!r}")
        if self.max_outputs < 1:
            raise ValueError(f"max_outputs must be >= 1, got {self.max_outputs!r}")
        if self.checkpoint_every < 1:
            raise ValueError(f"checkpoint_every must be >= 1 output, got {self.checkpoint_every!r}")


def checkpoint_path(outdir) -> Path:
    return Path(outdir) / "checkpoint.npz"


def read_checkpoint(path):
    """(engine state, rows, meta) of a checkpoint; ValueError (naming the file) otherwise."""
    try:
        state, meta, extra = state_io.load(path)
    except state_io.StateFileError as exc:
        raise ValueError(f"{exc}; use --fresh to start over") from None
    run = meta.get("run") or {}
    if run.get("version") != CHECKPOINT_VERSION or "rows" not in extra:
        raise ValueError(f"{path}: not a checkpoint of this runner (version {run.get('version')!r}, expected "
                         f"{CHECKPOINT_VERSION}); use --fresh to start over")
    return state, extra["rows"].tolist(), run


def log(msg, quiet=False):
    """A progress line (flushed), unless quiet: the one log helper of the study layer."""
    if not quiet:
        print(msg, flush=True)


_log = log


_OPTION_FIELDS = ("rolling", "twisting", "energy", "local_damping", "skin_fraction", "max_overlap_ratio", "threads",
                  "reorder", "kernel_isa")


def engine_options(sim) -> dict:
    """The engine options a run used (what decides its round-off as well as its physics: the
    skin, for one, sets when positions are wrapped), for the files the run writes."""
    o = sim.options
    return {k: getattr(o, k) for k in _OPTION_FIELDS if hasattr(o, k)}


def _record_engine_options(summary_path: Path, sim) -> None:
    """Adds 'engine_options' to a study's summary.json (left as it is when it has them)."""
    if not summary_path.exists():
        return
    s = json.loads(summary_path.read_text(encoding="utf-8"))
    if isinstance(s, dict) and "engine_options" not in s:
        s["engine_options"] = engine_options(sim)
        atomic_write_text(summary_path, json.dumps(s, indent=2, sort_keys=True, allow_nan=False))


def run(sim, study: Study, outdir, schedule: Schedule, resume: str = "auto", quiet: bool = False,
        bridge=None) -> RunResult:
    """Runs `study` on `sim` into `outdir` (see the module docstring); returns the RunResult
    (its `summary` is what study.finish returned).
    resume: 'auto' (use a checkpoint when there is one), 'always' (require one), 'never'
    (replace it). bridge(sim), if given, is called after every output (YADE viewer); a
    failing bridge is reported once and dropped."""
    if resume not in RESUME_MODES:
        raise ValueError(f"resume must be one of {', '.join(RESUME_MODES)}, got {resume!r}")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    for stale in outdir.glob(".*.tmp"):   # temp files of a write cut short by a kill
        try:
            stale.unlink()
        except OSError:
            pass
    ident = study.identity()
    dt = float(sim.dt_s)
    T = schedule.interval_s
    ck = checkpoint_path(outdir)
    rows, k, wall_before, resumed_from = [], 0, 0.0, None
    if ck.exists() and resume != "never":
        state, rows, meta = read_checkpoint(ck)
        if meta.get("identity") != ident:
            raise ValueError(f"{ck}: checkpoint of another configuration (path, amplitudes, frequency, "
                             f"specimen, seed, threads or output interval differ); use --fresh to start over")
        sim.set_state(state)
        study.restore(meta["study"])
        k, wall_before = int(meta["k"]), float(meta["wall_time_s"])
        resumed_from = dict(k=k, t_s=float(sim.time_s), step=int(sim.step_count))
        _log(f"[{study.label}] resuming from checkpoint at output {k} (t = {float(sim.time_s):.6g} s, "
             f"step {sim.step_count})", quiet)
    elif resume == "always":
        raise ValueError(f"--resume: no checkpoint in {outdir}")
    else:
        for old in ("summary.json", "final_state.npz"):
            if (outdir / old).exists():
                (outdir / old).unlink()
        study.start(sim)
    study.set_controller(sim)
    csv_path = outdir / "timeseries.csv"
    with open(csv_path, "w", encoding="utf-8") as fh:
        fh.write(csv_header(study.title, study.columns, study.header_lines(sim)))
        for r in rows:
            fh.write(format_row(r) + "\n")
    csv = open(csv_path, "a", encoding="utf-8")
    t_run0 = time.perf_counter()

    def save_checkpoint():
        csv.flush()
        meta = {"run": dict(version=CHECKPOINT_VERSION, identity=ident, k=k, study=study.state(),
                            wall_time_s=wall_before + time.perf_counter() - t_run0)}
        state_io.save(ck, sim.get_state(), meta=meta,
                      extra={"rows": np.asarray(rows, dtype=float).reshape(-1, len(study.columns))})

    if k == 0:
        rows.append(study.measure(sim))
        csv.write(format_row(rows[-1]) + "\n")
        study.after_output(sim, 0, rows, "steps_done")
    t_run0 = time.perf_counter()
    prog_dt = schedule.progress_interval_s
    next_prog = None if not prog_dt else (math.floor(k * T / prog_dt) + 1) * prog_dt
    steps_since, t_prog, t_ckpt = 0, time.perf_counter(), time.perf_counter()
    bridge_ok = bridge is not None
    n_max = schedule.max_outputs
    # SIGTERM is noted here and acted on after the output in progress (the engine step loop
    # runs without the GIL, so the handler runs when it returns). Signals reach only the main
    # thread's handlers; elsewhere the default action stays.
    terminated = []
    on_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: terminated.append(signum)) if on_main else None
    try:
        stop = "steps_done"
        while k < n_max:
            n = int(round((k + 1) * T / dt)) - int(sim.step_count)
            if n > 0:
                done, stop = sim.run(n)
                steps_since += done
            else:
                stop = "steps_done"
            k += 1
            rows.append(study.measure(sim))
            csv.write(format_row(rows[-1]) + "\n")
            study.after_output(sim, k, rows, stop)
            if bridge_ok:
                try:
                    bridge(sim)
                except Exception as exc:  # the bridge is optional: report once and go on without it
                    _log(f"[yade] bridge failed ({type(exc).__name__}: {exc}); no more O.bodies updates", quiet)
                    bridge_ok = False
            if stop == "steps_done":
                stop = study.stop_reason(sim, k, rows) or "steps_done"
            if stop != "steps_done":
                break
            if next_prog is not None and (float(sim.time_s) >= next_prog - 0.5 * T or k == n_max):
                now = time.perf_counter()
                sps = steps_since / max(now - t_prog, 1e-9)
                left = (n_max - k) * T / dt / max(sps, 1e-9)
                _log(f"[{study.label}] {study.progress(sim, rows[-1])}  {sps:8.0f} steps/s  time left <= {hms(left)}",
                     quiet)
                steps_since, t_prog = 0, now
                next_prog += prog_dt
            if k < n_max and (k % schedule.checkpoint_every == 0 or time.perf_counter() - t_ckpt > schedule.checkpoint_wall_s):
                save_checkpoint()
                t_ckpt = time.perf_counter()
            if terminated:
                save_checkpoint()
                stop = "terminated"
                break
            if schedule.max_wall_s is not None and wall_before + time.perf_counter() - t_run0 > schedule.max_wall_s:
                save_checkpoint()
                stop = "max_wall_time"
                break
        else:
            stop = schedule.limit_reason
    finally:
        if on_main:
            signal.signal(signal.SIGTERM, previous)
    csv.close()
    kept = stop in ("max_wall_time", "terminated")
    if stop == "max_wall_time":
        _log(f"[{study.label}] wall-clock limit reached: checkpoint kept, rerun to resume", quiet)
    elif stop == "terminated":
        _log(f"[{study.label}] SIGTERM: checkpoint kept at output {k}, rerun (or requeue) to resume", quiet)
    else:
        state_io.save(outdir / "final_state.npz", sim.get_state(),
                      meta={"what": f"final state of {study.label}", "engine_options": engine_options(sim)})
    result = RunResult(sim=sim, rows=rows, stop=stop, outputs=k,
                       wall_time_s=wall_before + time.perf_counter() - t_run0,
                       resumed_from=resumed_from, checkpoint_kept=kept)
    result.summary = study.finish(outdir, result)
    _record_engine_options(outdir / "summary.json", sim)
    if not kept and ck.exists():    # only once the outputs are written
        ck.unlink()
    if stop == "terminated":
        raise SystemExit(TERMINATED_EXIT_STATUS)
    return result



def resume_mode(args) -> str:
    """The run()'s resume argument from the shared options (--resume / --fresh,
    studies.core.params.RUN_PARAMS)."""
    return "always" if args.resume else ("never" if args.fresh else "auto")
