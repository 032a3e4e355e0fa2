"""Campaign 3's cyclic stage: undrained cyclic simple shear at gamma = 0.1 % by the bottom wall
(campaign 2's ShearStudy, its measures and outputs), to initial liquefaction (sigma'_v of the
measurement region below 1e-3 kPa) or the mode's cycle cap. The engine state at the end of every
cycle k, and at the liquefaction point, is saved as a branch checkpoint (cycles/cycle_KK.npz,
cycles/liquefaction.npz) that names the specimen it came from; cycles.json lists them.

Run once per specimen under a lock, so that the yade-batch rows of one specimen's branches share
it: the first row runs it, the others wait and then read cycles.json."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from engine_ext import atomic_io, state_io
from studies.campaign2 import config as C2
from studies.campaign2.measures import COL
from studies.campaign2.run import ShearStudy, schedule, shear_simulation
from studies.campaign2.specimen import void_ratios
from studies.campaign3 import config as C3
from studies.campaign3 import specimen as SP3
from studies.core import runner
from studies.core.filelock import FileLock, lock_path

CHECKPOINT_KIND = "campaign3 branch checkpoint"


def shear_config(cfg, specimen_path):
    """Campaign 2's run configuration of the cyclic stage (its ShearStudy runs it)."""
    c = C2.run_config(programme="cyclic", amplitude=cfg["amplitude"], frequency_hz=cfg["frequency_hz"], mode=cfg["mode"],
                      cycles=cfg["max_cycles"], n=max(cfg["n_particles"], 200), seed=cfg["seed"], threads=cfg["threads"],
                      young_Pa=cfg["young_Pa"], prep_mu=cfg["prep_mu"], specimen=str(specimen_path), label="cyclic")
    c.update(campaign=3, specimen_kind=cfg["specimen"], width_m=cfg["width_m"], notes=list(cfg["notes"]),
             liquefaction_sv_kPa=cfg["liquefaction_sv_kPa"])
    return c


class CyclicStage(ShearStudy):
    """ShearStudy with the branch checkpoints and the thesis's liquefaction stop."""

    def __init__(self, cfg3, cfg, info, outdir, figures=True):
        super().__init__(cfg, info, figures)
        self.cfg3, self.outdir = cfg3, Path(outdir)
        self.title = self.title.replace("campaign 2", "campaign 3 (cyclic stage)")

    def _save_branch_point(self, sim, name, row, cycle):
        """The engine state now, with the measures of the output just taken (row)."""
        e_g, e_c, _ = void_ratios(sim)
        meta = dict(kind=CHECKPOINT_KIND, specimen=self.info["specimen"], specimen_sha=self.info["specimen_sha"],
                    specimen_kind=self.cfg3["specimen"], campaign_identity=C3.identity(self.cfg3), cycle=cycle,
                    sigma_v_kPa=float(row[COL["sv_kPa"]]), p_kPa=float(row[COL["p_kPa"]]), e_global=float(e_g),
                    e_cube=float(e_c), Zm=float(row[COL["Zm"]]), Z=float(row[COL["Z"]]), t_s=float(sim.time_s),
                    step=int(sim.step_count))
        path = self.outdir / "cycles" / f"{name}.npz"
        path.parent.mkdir(parents=True, exist_ok=True)
        state_io.save(path, sim.get_state(), meta={"branch_point": meta})
        self.st.setdefault("branch_points", []).append(dict(meta, name=name, file=str(path)))

    def after_output(self, sim, k, rows, stop):
        super().after_output(sim, k, rows, stop)
        per = self.cfg["outputs_per_cycle"]
        if k > 0 and k % per == 0:
            self._save_branch_point(sim, f"cycle_{k // per:02d}", rows[-1], k // per)
        if rows[-1][COL["sv_kPa"]] < self.cfg3["liquefaction_sv_kPa"] and not self.st.get("liquefied_sv"):
            cyc = rows[-1][COL["cycle"]]
            self.st["liquefied_sv"] = dict(cycle=float(cyc), cycle_number=int(math.floor(cyc)) + 1, output=k)
            self._save_branch_point(sim, "liquefaction", rows[-1], "liq")

    def stop_reason(self, sim, k, rows):
        if self.st.get("liquefied_sv"):
            return "liquefied"
        return super().stop_reason(sim, k, rows)


def cyclic_stage(cfg, outdir, resume="auto", figures=True, quiet=False):
    """Runs the cyclic stage into outdir: (sim at its end, info, Specimen, specimen path, the
    study, the RunResult, Z per size class before shear)."""
    path, spec, _ = SP3.walled(cfg, quiet=quiet)
    c2 = shear_config(cfg, path)
    sim, info = shear_simulation(c2, quiet=quiet)
    by_class0, _ = SP3.coordination_by_class(sim)       # before shear (the restored specimen)
    study = CyclicStage(cfg, c2, info, outdir, figures)
    if not quiet:
        print(f"[campaign3 {cfg['label']}] cyclic stage: {cfg['n_particles']} particles, gamma 0.1 %, "
              f"{cfg['frequency_hz']:g} Hz, dt {float(sim.dt_s):.4g} s, up to {cfg['max_cycles']} cycles", flush=True)
    res = runner.run(sim, study, outdir, schedule(c2), resume=resume, quiet=quiet)
    return sim, info, spec, path, study, res, by_class0


def stage_dir(out_root, cfg):
    return Path(out_root) / cfg["label"]


def run_cyclic(cfg, out_root, resume="auto", figures=True, quiet=False):
    """The cyclic stage's record (cycles.json), run on first use under a lock."""
    root = stage_dir(out_root, cfg)
    rec_path = root / "cycles.json"
    root.mkdir(parents=True, exist_ok=True)
    with FileLock(lock_path(rec_path, "campaign3_cyclic")):
        if rec_path.is_file():
            rec = json.loads(rec_path.read_text())
            if rec.get("campaign_identity") == C3.identity(cfg):
                return rec
        sim, info, spec, path, study, res, by_class0 = cyclic_stage(cfg, root / "cyclic", resume, figures, quiet)
        if res.stop == "max_wall_time":
            raise RuntimeError("cyclic stage stopped at its wall-clock limit; rerun to resume")
        st = study.st
        liq = st.get("liquefied_sv")
        R = np.asarray(res.rows, dtype=float)
        prm = (spec.provenance or {}).get("parameters") or {}
        by_class = SP3.coordination_by_class(sim)[0]
        rec = dict(campaign_identity=C3.identity(cfg), config=cfg, specimen=str(path), specimen_sha=info["specimen_sha"],
                   specimen_record={k: prm.get(k) for k in (
                       "sigma_v_cube_Pa", "sigma_h_cube_Pa", "p_cube_Pa", "K0_cube", "e_global", "e_cube", "Z", "Zm",
                       "n0", "n1", "n_particles", "height_m", "wall_time_s", "d_min_m", "d_max_m", "final_cut_m",
                       "grading", "dt_s", "pour_young_Pa", "young_Pa", "mean_overlap_ratio")},
                   cycle_of_liquefaction=liq["cycle_number"] if liq else None,
                   liquefaction_cycle_fraction=liq["cycle"] if liq else None,
                   liquefied_p_complete=st.get("liquefied_cycle") is not None and res.stop == "liquefied_complete",
                   cycles_run=float(R[-1, COL["cycle"]]), stop=res.stop, wall_time_s=res.wall_time_s,
                   dt_s=float(sim.dt_s), branch_points=st.get("branch_points", []),
                   sv_end_of_cycle_kPa=[bp["sigma_v_kPa"] for bp in st.get("branch_points", []) if bp["cycle"] != "liq"],
                   Z_by_class_start=by_class0, Z_by_class_end=by_class)
        sr = rec["specimen_record"]
        sr["unstable0"] = (sr["n0"] + sr["n1"]) / sr["n_particles"] if sr.get("n_particles") else None
        atomic_io.atomic_write_text(rec_path, json.dumps(rec, indent=1, default=str))
        return rec


def load_branch_point(path, cfg, specimen_sha):
    """(state, meta) of a branch checkpoint; refuses one from another specimen or campaign."""
    try:
        state, meta, _ = state_io.load(path)
    except state_io.StateFileError as exc:
        raise ValueError(f"checkpoint: {exc}") from None
    bp = meta.get("branch_point") or {}
    if bp.get("kind") != CHECKPOINT_KIND:
        raise ValueError(f"checkpoint: {path} is not a campaign-3 branch checkpoint")
    if bp.get("specimen_sha") != specimen_sha:
        raise ValueError(f"checkpoint: {path} comes from another specimen ({bp.get('specimen')}, sha "
                         f"{bp.get('specimen_sha')}); this campaign's is sha {specimen_sha}")
    if bp.get("campaign_identity") != C3.identity(cfg):
        raise ValueError(f"checkpoint: {path} comes from another campaign configuration")
    return state, bp
