"""One reconsolidation branch on the shared runner: from a branch checkpoint of the cyclic stage
(the end of cycle k, or the liquefaction point), zero gravity, the bottom wall held, the top wall
moving down at the constant speed rate x H_start (engineering vertical strain rate), until
sigma'_v of the measurement region is back at the target (the specimen's sigma'_v0 by default).

Stresses compression-positive, in kPa; eps_v = (H_start - H) / H_start > 0 in compression;
e = the void ratio between the walls (V_between / V_solid - 1), the thesis's e of the specimen.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from engine_ext import atomic_io
from studies.campaign2.measures import centroid_distance
from studies.campaign2.specimen import BOTTOM, TOP, cube_stress, in_box
from studies.campaign3 import analysis, config as C3
from studies.campaign3.columns import COL, COLUMNS
from studies.campaign3.specimen import coordination_by_class
from studies.core import runner


class Branch(runner.Study):
    def __init__(self, ccfg, bcfg, info, bp, sigma_v0_kPa, figures=True):
        self.ccfg, self.bcfg, self.info, self.bp, self.figures = ccfg, bcfg, info, bp, figures
        self.target_kPa = bcfg["target_kPa"] or sigma_v0_kPa
        self.sigma_v0_kPa = sigma_v0_kPa
        self.label = f"{ccfg['label']}/{bcfg['label']}"
        what = "the liquefaction point" if bp["cycle"] == "liq" else f"the end of cycle {bp['cycle']}"
        self.title = (f"campaign 3, reconsolidation from {what} ({ccfg['specimen']}disperse, {ccfg['mode']} mode): "
                      f"top wall down at {bcfg['rate_per_s']:g} 1/s to sigma'_v = {self.target_kPa:.4g} kPa")
        self.columns = COLUMNS
        self.st, self.resumed = {}, False

    def identity(self):
        return C3.identity(self.ccfg) + ":" + C3.identity(self.bcfg) + ":" + str(self.bp["step"])

    def state(self):
        return self.st

    def restore(self, state):
        self.st, self.resumed = state, True

    def start(self, sim):
        zb, zt = sorted(sim.wall_positions_m()[:2])
        r = np.asarray(sim.radii_m)
        self.st = dict(t0_s=float(sim.time_s), step0=int(sim.step_count), H0_m=float(zt - zb),
                       solid_m3=float((4.0 / 3.0 * math.pi * r ** 3).sum()),
                       D_c_start=self._dc(sim), Z_by_class_start=coordination_by_class(sim)[0])

    def _dc(self, sim):
        x = np.asarray(sim.positions_m)
        m = in_box(x, np.asarray(self.info["cube_lo_m"]), np.asarray(self.info["cube_hi_m"]))
        return float(centroid_distance(sim, m, self.info["r50_m"]))

    def set_controller(self, sim):
        if self.resumed:
            return
        sim.set_gravity((0.0, 0.0, 0.0))
        sim.hold_wall(BOTTOM)
        sim.set_wall_velocity(TOP, (0.0, 0.0, -self.bcfg["rate_per_s"] * self.st["H0_m"]))

    def header_lines(self, sim):
        b = self.bp
        return [f"specimen {self.info['specimen']} (sha {self.info['specimen_sha']}); branch checkpoint at cycle "
                f"{b['cycle']}, sigma'_v {b['sigma_v_kPa']:.6g} kPa, t = {b['t_s']:.6g} s",
                f"sigma'_v0 = {self.sigma_v0_kPa:.6g} kPa (the specimen's, before cyclic shear); dt = "
                f"{float(sim.dt_s):.6g} s; {self.ccfg['rate_reading']}"] + [f"note: {n}" for n in
                                                                          self.ccfg["notes"] + self.bcfg["notes"]]

    def measure(self, sim):
        s = cube_stress(sim)
        zb, zt = sorted(sim.wall_positions_m()[:2])
        H = np.asarray(sim.cell_H_m)
        e_g = H[0, 0] * H[1, 1] * (zt - zb) / self.st["solid_m3"] - 1.0    # as void_ratios, its solid volume kept
        ws = sim.wall_stresses()
        cs = sim.contact_stats()
        n = float(cs["n_particles"])
        sv = float(s[2, 2])
        sh = 0.5 * float(s[0, 0] + s[1, 1])
        d50 = 2 * self.info["r50_m"]
        I = self.bcfg["rate_per_s"] * d50 * math.sqrt(C3.C.density_kg_m3 / sv) if sv > 0 else float("inf")
        return [float(sim.time_s) - self.st["t0_s"], float(sim.step_count - self.st["step0"]),
                (self.st["H0_m"] - (zt - zb)) / self.st["H0_m"], float(e_g), sv / 1e3, sh / 1e3,
                float(np.trace(s) / 3) / 1e3, sh / sv if sv > 0 else float("nan"),
                float(ws[TOP]["normal_stress_Pa"]) / 1e3, float(ws[BOTTOM]["normal_stress_Pa"]) / 1e3,
                float(cs["Z"]), float(cs["Zm"]), (cs["n0"] + cs["n1"]) / n, I, float(sim.energy()["kinetic_J"]),
                float(cs["mean_overlap_ratio"])]

    def stop_reason(self, sim, k, rows):
        return "target_reached" if rows[-1][COL["sv_kPa"]] >= self.target_kPa else None

    def progress(self, sim, row):
        return (f"eps_v {100 * row[COL['eps_v']]:.4f} %  e {row[COL['e']]:.5f}  sigma'_v {row[COL['sv_kPa']]:9.4f} kPa"
                f"  Zm {row[COL['Zm']]:.2f}")

    def finish(self, outdir, result):
        from studies.campaign3 import outputs
        st = self.st
        st["D_c_end"] = self._dc(result.sim)
        st["Z_by_class_end"] = coordination_by_class(result.sim)[0]
        summ = summarize(self, result)
        return outputs.write_branch(Path(outdir), self, summ, result.rows, figures=self.figures)


def summarize(b, result):
    R = np.asarray(result.rows, dtype=float)
    bp, st = b.bp, b.st
    sig_start = float(bp["sigma_v_kPa"])
    e0, e_end = float(R[0, COL["e"]]), float(R[-1, COL["e"]])
    return dict(
        k=bp["cycle"], label=b.bcfg["label"], rate_per_s=b.bcfg["rate_per_s"], target_kPa=b.target_kPa,
        sigma_v0_kPa=b.sigma_v0_kPa, sigma_v_start_kPa=sig_start, e0=e0, e_final=e_end,
        delta_e=e0 - e_end, log10_sigma_ratio=math.log10(b.sigma_v0_kPa / sig_start) if sig_start > 0 else None,
        C_r=analysis.recompression_index(e0, e_end, b.sigma_v0_kPa, sig_start),
        **split_keys(R, sig_start),
        K0_after=float(R[-1, COL["K0"]]), K0_start=float(R[0, COL["K0"]]),
        Zm_start=float(R[0, COL["Zm"]]), Zm_end=float(R[-1, COL["Zm"]]), Z_start=float(R[0, COL["Z"]]),
        Z_end=float(R[-1, COL["Z"]]), unstable_start=float(R[0, COL["unstable_frac"]]),
        unstable_end=float(R[-1, COL["unstable_frac"]]), unstable_max=float(R[:, COL["unstable_frac"]].max()),
        D_c_start=st["D_c_start"], D_c_end=st["D_c_end"], Z_by_class_start=st["Z_by_class_start"],
        Z_by_class_end=st["Z_by_class_end"], eps_v_final=float(R[-1, COL["eps_v"]]), stop=result.stop,
        outputs=result.outputs, steps=int(R[-1, COL["step"]]), wall_time_s=result.wall_time_s,
        I_at_1kPa=_I_at(R, 1.0), I_at_0p1kPa=_I_at(R, 0.1), notes=b.ccfg["notes"] + b.bcfg["notes"],
        conventions="compression-positive stresses in kPa; eps_v > 0 in compression; e between the walls")


def split_keys(R, sigma_start_kPa):
    """The summary keys that come from analysis.split of a branch's time series."""
    sp = analysis.split(R[:, COL["eps_v"]], R[:, COL["e"]], R[:, COL["sv_kPa"]], max(sigma_start_kPa, 0.0))
    return dict(delta_e_liquefied=sp["delta_e_liquefied"], delta_e_solidified=sp["delta_e_solidified"],
                solidified_entry_kPa=sp["solidified_entry_kPa"], m_exponent=sp["m_exponent"],
                fit_log10_A=sp["fit_log10_A"], m_fitted_bins=sp["fitted_bins"], E_s_bins_kPa=sp["bins"],
                split_rule=sp["rule"])


def refresh(branch_dir, rows):
    """Rederives a finished branch's split keys from its time series (the rule may be newer than
    the run); returns the summary."""
    p = Path(branch_dir) / "summary.json"
    summ = json.loads(p.read_text())
    summ.update(split_keys(np.asarray(rows, dtype=float), summ["sigma_v_start_kPa"]))
    write_json(p, summ)
    return summ


def _I_at(R, s_kPa):
    env = analysis.envelope(R[:, COL["sv_kPa"]])
    hit = env >= s_kPa
    return float(R[int(np.argmax(hit)), COL["I"]]) if hit.any() and env[0] < s_kPa else None


def schedule(bcfg):
    T = bcfg["strain_per_output"] / bcfg["rate_per_s"]
    n = int(round(bcfg["max_strain"] / bcfg["strain_per_output"]))
    return runner.Schedule(interval_s=T, max_outputs=n, limit_reason="max_strain", checkpoint_every=500,
                           checkpoint_wall_s=300.0, progress_interval_s=250 * T)


def at_branch_point(sim):
    """The branch's clock: time and step count from zero (the runner's output times count from
    there); every other part of the state is the branch point's, untouched."""
    st = sim.get_state()
    st["time_s"], st["step_count"] = 0.0, 0
    sim.set_state(st)


def run_branch(ccfg, bcfg, sim, info, bp, sigma_v0_kPa, outdir, resume="auto", figures=True, quiet=False):
    """Runs the branch on sim (at the branch point, at_branch_point applied) into outdir; returns
    its summary."""
    study = Branch(ccfg, bcfg, info, bp, sigma_v0_kPa, figures)
    res = runner.run(sim, study, Path(outdir), schedule(bcfg), resume=resume, quiet=quiet)
    return res.summary


def write_json(path, d):
    atomic_io.atomic_write_text(Path(path), json.dumps(d, indent=1, default=str))
