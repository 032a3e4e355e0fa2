"""One angle-of-repose run on the shared runner (studies.core.runner): the phases, the measures of
each output, the stop when the heap is at rest, and the outputs.

Phases (the study's state, kept in checkpoints):
  0 drop    the loose fill falls under drop_gravity_fraction x g with the cylinder held, until
            its kinetic energy is below rest_fraction of its peak (after settle_min_s; at most
            settle_max_s). A reduced g keeps the drop's impacts gentle: the impact overlap grows
            as sqrt(g h), and the campaign-3 fill dropped under g reached 20 % of d at the quick
            stiffness (the engine's max_overlap_ratio stop);
  1 settle  gravity is set to g and the column settles again, the same way (skipped when the
            drop is at full g);
  2 lift    the cylinder rises at lift_speed_m_per_s; once its rim is a diameter above the
            highest particle top it is held again;
  3 rest    until the kinetic energy is below rest_fraction of its peak since the lift
            began ('at_rest'), or rest_max_s has passed ('rest_time_limit').
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from studies.core import runner
from studies.repose import outputs
from studies.repose.config import config_identity
from studies.repose.measures import COL, COLUMNS, angle_of_repose, heap_profile
from studies.repose.scene import BASE, CYLINDER, build


class ReposeStudy(runner.Study):
    def __init__(self, cfg, info, figures=True):
        self.cfg, self.info, self.figures = cfg, info, figures
        self.label = cfg["label"]
        self.title = (f"angle of repose, campaign {cfg['campaign']} particles, mu = {cfg['mu']:g}, "
                      f"mu_r = {cfg['mu_rolling']:g}, seed {cfg['seed']} ({cfg['mode']} mode)")
        self.columns = COLUMNS
        self.st = dict(phase=0, peak_J=0.0, phase_t0_s=0.0, clear_t_s=None,
                       drop_at_rest=None, settle_at_rest=None, settled_top_m=None)

    def identity(self):
        return config_identity(self.cfg)

    def state(self):
        return dict(self.st)

    def restore(self, state):
        self.st = dict(state)

    def header_lines(self, sim):
        c = self.cfg
        return [f"scaling against the thesis's scene: {c['scaling']}",
                f"cylinder: radius {c['cylinder_radius_m']:.6g} m (D = {c['cylinder_ratio']:g} d), axis at "
                f"x, y = {self.info['axis_m'][0]:.6g}, {self.info['axis_m'][1]:.6g} m, lifted at "
                f"{c['lift_speed_m_per_s']:g} m/s; base plate z = 0; gravity {c['gravity_m_per_s2']:g} m/s^2 along -z",
                f"dt = {float(sim.dt_s):.6g} s (Eq. 3.23, N = {c['steps_per_cycle_N']:g}); E = {c['young_Pa']:.6g} Pa; "
                f"at rest: kinetic energy < {c['rest_fraction']:g} x its peak"]

    def measure(self, sim):
        c, st = self.cfg, self.st
        x, r = np.asarray(sim.positions_m), np.asarray(sim.radii_m)
        ke = float(sim.energy()["kinetic_J"])     # translational + rotational (the engine's sum)
        st["peak_J"] = max(st["peak_J"], ke)
        ratio = ke / st["peak_J"] if st["peak_J"] > 0 else 1.0
        prof = heap_profile(x, r, self.info["axis_m"], c["n_bins"], c["n_sectors"], c["toe_quantile"])
        ang = angle_of_repose(prof, c["trim_bins"])["angle_deg"] if st["phase"] >= 2 else float("nan")
        cs = sim.contact_stats()
        w = sim.walls()
        return [float(sim.time_s), float(st["phase"]), ke, ratio, float(sim.wall_points_m()[CYLINDER][2]),
                float((x[:, 2] + r).max()), prof["toe_m"], ang, float(cs["n_contacts"]), float(cs["Z"]),
                float(cs["max_overlap_ratio"]), float(w[BASE]["normal_force_N"]), float(w[CYLINDER]["normal_force_N"])]

    def start(self, sim):
        sim.set_gravity((0.0, 0.0, -self.cfg["gravity_m_per_s2"] * self.cfg["drop_gravity_fraction"]))

    def _enter(self, phase, sim):
        self.st.update(phase=phase, phase_t0_s=float(sim.time_s))
        if phase != 3:       # each phase's own peak; the rest is measured against the collapse's
            self.st["peak_J"] = 0.0
        if phase == 1:
            sim.set_gravity((0.0, 0.0, -self.cfg["gravity_m_per_s2"]))
        elif phase == 2:
            sim.set_wall_velocity(CYLINDER, (0.0, 0.0, self.cfg["lift_speed_m_per_s"]))
        elif phase == 3:
            sim.hold_wall(CYLINDER)
            self.st["clear_t_s"] = float(sim.time_s)

    def _settled(self, row, t):
        c, since = self.cfg, t - self.st["phase_t0_s"]
        rest = since >= c["settle_min_s"] and row[COL["ke_ratio"]] < c["rest_fraction"]
        return rest, rest or since >= c["settle_max_s"]

    def after_output(self, sim, k, rows, stop):
        c, st, row = self.cfg, self.st, rows[-1]
        t = float(sim.time_s)
        if st["phase"] == 0:
            rest, done = self._settled(row, t)
            if done:
                st["drop_at_rest"] = bool(rest)
                if c["drop_gravity_fraction"] < 1.0:
                    self._enter(1, sim)
                else:
                    st["settle_at_rest"], st["settled_top_m"] = bool(rest), row[COL["heap_top_m"]]
                    self._enter(2, sim)
        elif st["phase"] == 1:
            rest, done = self._settled(row, t)
            if done:
                st["settle_at_rest"], st["settled_top_m"] = bool(rest), row[COL["heap_top_m"]]
                self._enter(2, sim)
        elif st["phase"] == 2:
            if row[COL["cylinder_z_m"]] > row[COL["heap_top_m"]] + c["diameter_m"]:
                self._enter(3, sim)

    def stop_reason(self, sim, k, rows):
        c, st = self.cfg, self.st
        if st["phase"] != 3:
            return None
        if rows[-1][COL["ke_ratio"]] < c["rest_fraction"]:
            return "at_rest"
        if float(sim.time_s) - st["clear_t_s"] >= c["rest_max_s"]:
            return "rest_time_limit"
        return None

    def progress(self, sim, row):
        names = ("drop", "settle", "lift", "rest")
        return (f"t = {row[COL['t_s']]:.4f} s  {names[int(row[COL['phase']])]:6s} KE/peak {row[COL['ke_ratio']]:.2e}  "
                f"rim {row[COL['cylinder_z_m']] * 1e3:6.2f} mm  top {row[COL['heap_top_m']] * 1e3:6.2f} mm  "
                f"angle {row[COL['angle_deg']]:5.2f} deg")

    def finish(self, outdir, result):
        return outputs.write_run(Path(outdir), self.cfg, self.info, self.st, result, figures=self.figures)


def schedule(cfg, info):
    """Outputs every output_interval_s, up to the settle cap + a lift past the loose column + the rest cap."""
    lift_s = (info["cylinder_length_m"] + 2 * cfg["diameter_m"]) / cfg["lift_speed_m_per_s"]
    total = 2 * cfg["settle_max_s"] + lift_s + cfg["rest_max_s"]
    T = cfg["output_interval_s"]
    return runner.Schedule(interval_s=T, max_outputs=int(total / T) + 2, limit_reason="max_time",
                           checkpoint_every=25, checkpoint_wall_s=300.0, max_wall_s=cfg["max_wall_s"],
                           progress_interval_s=25 * T)


def run_scene(cfg, out_root, resume="auto", figures=True, quiet=False, bridge=None):
    """Runs one configuration into out_root/<label>/; returns its summary."""
    sim, info = build(cfg)
    out = Path(out_root) / cfg["label"]
    if not quiet:
        print(f"[{cfg['label']}] {sim.n_particles} particles, dt = {float(sim.dt_s):.4g} s; scaling: {cfg['scaling']}",
              flush=True)
    res = runner.run(sim, ReposeStudy(cfg, info, figures), out, schedule(cfg, info), resume=resume, quiet=quiet,
                     bridge=bridge)
    return res.summary
