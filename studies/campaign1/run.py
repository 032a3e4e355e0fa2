"""One campaign-1 path run on the shared runner (studies/core/runner.py): the Study that gives the
runner campaign 1's columns, measures, controller and outputs, and run_path."""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from studies.campaign1 import box, directions, figures, network, outputs
from studies.campaign1.config import CHECKPOINT_WALL_S, E_TOLERANCE, config_identity
from studies.campaign1.measures import (COL, COLUMNS, ROSE_CYCLES, PTTracker, interior_void_ratio, measure_row,
                                        rose_data)
from studies.campaign1.paths import make_strain_path
from studies.campaign1.specimens import (log, make_simulation, preparation_record, run_specimen,
                                         specimen_void_ratio)
from studies.core import runner
from studies.specimen import format as specimen_format


class PathStudy(runner.Study):
    """Campaign 1 on one strain path: the reference cell H0 and p'0 at the start, the
    phase-transformation tracker and the rose snapshots between outputs. In the box of six
    walls (cfg['boundary'] == 'box') the rows also hold the wall-force stress, the inner cube's
    Love-Weber stress and the box volume against det F (studies.campaign1.box)."""

    def __init__(self, cfg, spec_path, spec_sha, e_spec, warn_e=None, figures=True, quiet=False, t_wall0=None,
                 walled=False):
        self.cfg, self.spec_path, self.spec_sha, self.e_spec, self.warn_e = cfg, spec_path, spec_sha, e_spec, warn_e
        # the box measures for the box boundary, and for a --specimen FILE of six walls
        self.box = cfg.get("boundary", "periodic") == "box" or bool(walled)
        self.tracker, self.energy0 = None, None
        self.columns = COLUMNS + (box.COLUMNS if self.box else [])
        self.figures, self.quiet = figures, quiet
        self.t_wall0 = time.perf_counter() if t_wall0 is None else t_wall0   # the whole run, specimen included
        self.label = cfg["label"]
        self.title = "campaign 1 time series: " + cfg["label"]
        self.f = cfg["frequency_hz"]
        self.outputs_per_cycle = 1.0 / (cfg["output_interval_s"] * self.f)
        self.rose_at = {int(round(c * self.outputs_per_cycle)): c for c in ROSE_CYCLES}
        self.pt = PTTracker(self.outputs_per_cycle)
        self.roses = {}
        self.outdir = None            # set by run_path: where the network snapshots go
        self.e_interior = self.n_interior = None
        self.preparation = None

    def identity(self):
        return config_identity(self.cfg, self.spec_sha)

    def start(self, sim):
        self.e_interior, self.n_interior = interior_void_ratio(sim)
        self.H0 = np.asarray(sim.cell_H_m).copy()
        self.p0_Pa = float(np.trace(np.asarray(sim.stress_Pa())) / 3.0)
        self.V0_m3 = float(sim.volume_m3)
        self.energy0 = dict(sim.energy())
        if self.box:
            self.tracker = box.DeliveredTracker(sim)

    def state(self):
        d = dict(H0=self.H0.tolist(), p0_Pa=self.p0_Pa, roses=self.roses, pt=self.pt.to_json(), config=self.cfg,
                 e_interior=self.e_interior, n_interior=self.n_interior)
        d["energy0"] = self.energy0
        if self.box:
            d["V0_m3"] = self.V0_m3
            d["tracker"] = self.tracker.state()
        return d

    def restore(self, st):
        self.V0_m3 = float(st.get("V0_m3", 0.0))
        self.energy0 = st.get("energy0")
        if self.box:
            self.tracker = box.DeliveredTracker.from_state(st["tracker"]) if "tracker" in st else None
        self.H0 = np.asarray(st["H0"], dtype=float)
        self.e_interior, self.n_interior = st.get("e_interior"), st.get("n_interior")
        self.p0_Pa = float(st["p0_Pa"])
        self.roses = st["roses"]
        self.pt = PTTracker.from_json(st["pt"], self.outputs_per_cycle)

    def set_controller(self, sim):
        self.H0_inv = np.linalg.inv(self.H0)
        c = self.cfg
        sim.set_strain_path(make_strain_path(c["amplitudes"], self.f, c["ramp_cycles"], 0.0, c["liquefaction_p_Pa"]))

    def header_lines(self, sim):
        c = self.cfg
        e = self.e_spec
        return [f"path {c['path']}, amplitudes {json.dumps(c['amplitudes'])}, phases {json.dumps(c['phases_rad'])},"
                f" f = {self.f:g} Hz, ramp {c['ramp_cycles']:g} cycles, p'0 = {self.p0_Pa / 1e3:.6g} kPa",
                f"specimen: N = {int(sim.n_particles)}, e = {e if e is None else round(e, 5)} (label e = "
                f"{c['e_label']:g}); output interval {c['output_interval_s']:.6g} s"]

    def measure(self, sim):
        row = measure_row(sim, self.H0_inv, self.p0_Pa, self.f)
        return row + box.measure_row(sim, self.V0_m3, self.tracker, self.energy0) if self.box else row

    def after_output(self, sim, k, rows, stop):
        if k == 0:
            self.roses["0"] = dict(cycle=0.0, t_s=0.0, **rose_data(sim))
            self._network(sim, "0", 0.0)
            return
        self.pt.update(rows, len(rows) - 1, self.p0_Pa / 1e3, self.cfg["liquefaction_p_Pa"] / 1e3)
        if k in self.rose_at and str(k) not in self.roses and stop == "steps_done":
            self.roses[str(k)] = dict(cycle=self.rose_at[k], t_s=float(sim.time_s), **rose_data(sim))
            self._network(sim, str(k), self.rose_at[k])

    def _network(self, sim, tag, cycle):
        """The contact network at a rose snapshot, for the force-chain pictures: written at once
        (network/<tag>.npz), so that a resumed run keeps the snapshots its first part took."""
        if self.outdir is not None:
            network.save(Path(self.outdir) / "network" / f"{tag}.npz", sim, cycle)

    def progress(self, sim, r):
        return (f"cycle {float(sim.time_s) * self.f:7.3f}  p' = {r[COL['p_kPa']]:10.4f} kPa  ESRR = "
                f"{r[COL['ESRR']]:.4f}  Z = {r[COL['Z']]:.3f}  I = {r[COL['I']]:.2e}")

    def finish(self, outdir, res):
        """Summary, roses, figures and README (the time series and final state are the runner's)."""
        sim, cfg = res.sim, self.cfg
        self.roses["final"] = dict(cycle=float(sim.time_s) * self.f, t_s=float(sim.time_s), **rose_data(sim))
        self._network(sim, "final", float(sim.time_s) * self.f)
        rf = res.resumed_from
        resumed = None if rf is None else dict(k=rf["k"], cycle=rf["k"] / self.outputs_per_cycle, step=rf["step"])
        s = outputs.summary(cfg, res.rows, self.pt, res.stop, self.p0_Pa, self.e_spec, self.warn_e, sim,
                            res.wall_time_s, self.spec_path, self.spec_sha, resumed, self.outputs_per_cycle,
                            time.perf_counter() - self.t_wall0)
        s["boundary"] = "six_walls" if self.box else "periodic"
        s["energy_J"] = dict(start=self.energy0, end=dict(sim.energy()), volume_m3=float(sim.volume_m3),
                             note="engine energy bookkeeping (totals since the specimen's start of the path: "
                                  "start is the path's t = 0); dissipation = the dissipated_* terms' growth")
        s["preparation"] = self.preparation
        s["e_global"], s["e_interior"], s["n_interior"] = self.e_spec, self.e_interior, self.n_interior
        s["e_interior_definition"] = ("the central half of the cell along each edge (fractional coordinates "
                                      "0.25-0.75), by particle centres, before loading")
        if self.box:
            k = len(COLUMNS) + [c.name for c in box.COLUMNS].index("box_volume_rel")
            s["box"] = dict(walls="six frictionless cell-face walls that deform with the path (E = "
                                  f"{box.PREP['box_wall_young_Pa']:g} Pa)", inner_cube_fractional=box.INNER_CUBE,
                            max_abs_box_volume_rel=float(np.max(np.abs(np.asarray(res.rows)[:, k]))))
        s["directions"] = directions.write(outdir, res.rows, [c.name for c in self.columns], self.label,
                                           figures=self.figures, liquefied=res.stop == "liquefied")
        outputs.write_summary(outdir, s)
        outputs.write_rose(outdir, self.roses)
        if self.figures:
            try:
                figures.make_figures(outdir, res.rows, self.roses, cfg)
                network.figure(outdir, title=self.label)
            except Exception as exc:  # figures are a convenience; the data files are written
                log(f"[{self.label}] figures failed: {type(exc).__name__}: {exc}", self.quiet)
        outputs.write_readme(outdir, cfg, s)
        return s


def run_path(cfg, out_root, resume="auto", figures=True, quiet=False, bridge=None, progress_every=1.0,
             initial_history=True):
    """Runs one path (cfg from config.run_config) into out_root/<label>/; returns the summary dict.
    initial_history=False starts with the specimen's tangential springs and rolling moments at zero
    (as a LAMMPS data file must: studies.interop.lammps_path)."""
    t_wall0 = time.perf_counter()
    # the specimen: --specimen FILE as given, otherwise the target-e specimen (made on first use)
    spec, state0, spec_path = run_specimen(cfg, quiet)
    spec_sha = specimen_format.read_meta(str(spec_path))["checksum"]["hexdigest"]
    e_spec = specimen_void_ratio(spec)
    warn_e = None
    if abs(e_spec - cfg.get("e_target", cfg["e_label"])) > E_TOLERANCE:   # only possible with --specimen FILE
        warn_e = (f"the specimen's void ratio e = {e_spec:.4f} ({spec_path.name}) differs from the requested "
                  f"e = {cfg['e_label']:g} by {abs(e_spec - cfg['e_label']):.4f} (> {E_TOLERANCE:g}): e = "
                  f"{cfg['e_label']:g} is only a label of this run")
        log("[warning] " + warn_e, quiet)
    walled = not all(spec.periodic)
    if walled:
        box.check_amplitudes(spec.cell_H_m, cfg["amplitudes"], cfg["frequency_hz"], float(2 * np.mean(spec.radii_m)))
    sim = make_simulation(spec, state0, cfg["threads"], energy=walled or cfg.get("energy", False))
    if not initial_history:
        st = sim.get_state()
        for k in ("pair_tangential_force_N", "pair_rolling_moment_Nm"):
            st[k] = np.zeros_like(np.asarray(st[k]))
        sim.set_state(st)
    study = PathStudy(cfg, spec_path, spec_sha, e_spec, warn_e, figures, quiet, t_wall0,
                      walled=walled)
    study.outdir = Path(out_root) / cfg["label"]
    study.preparation = preparation_record(spec)
    f, T_out, dt = cfg["frequency_hz"], cfg["output_interval_s"], float(sim.dt_s)
    opc = study.outputs_per_cycle
    n_out_cycles = int(math.ceil(cfg["max_cycles"] * opc - 1e-9))
    n_out_max = n_out_cycles
    if cfg["max_time_s"] is not None:
        n_out_max = min(n_out_max, int(math.ceil(cfg["max_time_s"] / T_out - 1e-9)))
    schedule = runner.Schedule(
        interval_s=T_out, max_outputs=n_out_max, limit_reason="max_time" if n_out_max < n_out_cycles else "max_cycles",
        checkpoint_every=max(1, int(round(cfg["checkpoint_every_cycles"] * opc))), checkpoint_wall_s=CHECKPOINT_WALL_S,
        max_wall_s=cfg["max_wall_s"], progress_interval_s=progress_every / f)
    log(f"[{cfg['label']}] f = {f:g} Hz, dt = {dt:.4g} s, {1.0 / (f * dt):.0f} steps/cycle, output every "
        f"{T_out:.4g} s ({opc:.4g}/cycle), up to {cfg['max_cycles']:g} cycles, N = {sim.n_particles}, "
        f"e = {e_spec:.4f}", quiet)
    res = runner.run(sim, study, Path(out_root) / cfg["label"], schedule, resume=resume, quiet=quiet, bridge=bridge)
    s = res.summary
    log(f"[{cfg['label']}] done: {res.stop}; liquefied = {s['liquefied']}, cycles = {s['cycles_run']:.3f}, "
        f"NDE = {s['nde_final']:.4g}, wall {res.wall_time_s:.1f} s", quiet)
    return s
