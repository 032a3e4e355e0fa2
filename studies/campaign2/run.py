"""One campaign-2 run on the shared runner (studies.core.runner): undrained (constant-volume) simple
shear of the walled specimen by its bottom wall, or of the periodic specimen by the cell.

Walls: both walls become no-slip and no-roll (the particles touching them neither slide nor
roll); the top wall is held; the bottom wall follows u_x(t) = gamma(t) H from where it is
(u = rate t monotonic, A H sin(2 pi f t) cyclic, no ramp: the thesis states none), its height
fixed, so the volume between the walls is constant. Periodic: the cell follows
F = 1 + gamma(t) (-e_x (x) e_z) (the same shear sense: the bottom moves +x relative to the top).

The study's state (kept in checkpoints, JSON): the particles' unwrapped displacements since the
start, the positions at the last output, the layer profiles of every output, the roses, D_c and
the volume-fraction maps taken so far, and the liquefaction record.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import engine_ext as ee

from studies.campaign2 import measures as M
from studies.campaign2.config import C, config_identity
from studies.campaign2.measures import COL, COLUMNS
from studies.campaign2.specimen import BOTTOM, TOP, cube_bounds, in_box
from studies.core import runner

ROSE_STRAINS = (0.001, 0.01, 0.1, 0.4, 1.0)      # monotonic roses at these gamma (and at the start)
MAP_CYCLE = 10                                   # the zx volume-fraction map at the end of cycle 10


def gamma_of(cfg, t):
    """(gamma, d gamma / dt) of the programme at time t since the start of shear."""
    if cfg["programme"] == "monotonic":
        return cfg["rate_per_s"] * t, cfg["rate_per_s"]
    w = 2 * math.pi * cfg["frequency_hz"]
    return cfg["amplitude"] * math.sin(w * t), cfg["amplitude"] * w * math.cos(w * t)


class ShearStudy(runner.Study):
    def __init__(self, cfg, info, figures=True):
        self.cfg, self.info, self.figures = cfg, info, figures
        self.label = cfg["label"]
        self.walls = cfg["boundary"] == "walls"
        what = "monotonic" if cfg["programme"] == "monotonic" else \
            f"cyclic, amplitude {100 * cfg['amplitude']:g} %, {cfg['frequency_hz']:.4g} Hz"
        self.title = (f"campaign 2, undrained simple shear ({what}), "
                      f"{'bottom wall, x-y periodic' if self.walls else 'periodic cell'}, "
                      f"{cfg['n_particles']} particles ({cfg['mode']} mode)")
        self.columns = COLUMNS
        self.resumed = False
        self.st = {}

    def identity(self):
        return config_identity(self.cfg) + ":" + self.info["specimen_sha"]

    def state(self):
        return self.st

    def restore(self, state):
        self.st, self.resumed = state, True

    # ---- set-up -------------------------------------------------------------------------
    def start(self, sim):
        x = np.asarray(sim.positions_m)
        e = sim.energy()
        self.st = dict(t0_s=float(sim.time_s), step0=int(sim.step_count), x_prev=x.tolist(),
                       u=np.zeros_like(x).tolist(), e0_J=self._energy_sum(e), elastic0_J=float(e["elastic_J"]),
                       V0_m3=self._volume(sim), wall_x0_m=float(sim.wall_points_m()[BOTTOM][0]) if self.walls else 0.0,
                       layers=[], roses=[], dc=[], maps=[], liquefied_cycle=None,
                       cycle_p_max_kPa=0.0)

    def set_controller(self, sim):
        if self.resumed:        # the controllers are part of the engine state restored
            return
        c = self.cfg
        if self.walls:
            for k in (BOTTOM, TOP):
                sim.set_wall_law(k, C.wall_young_Pa, C.mu, C.mu_rolling, True, True)
            sim.hold_wall(TOP)
            Hh = self.info["height_m"]
            if c["programme"] == "monotonic":
                sim.set_wall_program(BOTTOM, (1.0, 0.0, 0.0), rate_m_per_s=c["rate_per_s"] * Hh)
            else:
                sim.set_wall_program(BOTTOM, (1.0, 0.0, 0.0), amplitude_m=c["amplitude"] * Hh,
                                     frequency_hz=c["frequency_hz"])
        elif c["programme"] == "monotonic":
            sim.set_strain_path(ee.strain_path(frequency_hz=1.0, ramp_cycles=0.0, gzx=-c["rate_per_s"],
                                               linear=("gzx",)))
        else:
            sim.set_strain_path(ee.strain_path(frequency_hz=c["frequency_hz"], ramp_cycles=0.0, gzx=c["amplitude"],
                                               phases_rad={"gzx": math.pi}))

    def header_lines(self, sim):
        c, i = self.cfg, self.info
        lines = [f"specimen: {i['specimen']} (sha {i['specimen_sha']})",
                 f"height {i['height_m']:.6g} m, section {i['width_m']:.6g} m square, cube {i['cube_lo_m']} - "
                 f"{i['cube_hi_m']} m; dt = {float(sim.dt_s):.6g} s (Eq. 3.23, N = {c['steps_per_cycle_N']:g})",
                 f"peak shear rate {c['peak_rate_per_s']:.4g} 1/s, I at p'0 = {c['inertial_number_at_p0']:.3g} "
                 f"(limit 2.5e-3 at {c['rate_limit_per_s']:.4g} 1/s)"]
        return lines + [f"note: {n}" for n in c["notes"]]

    # ---- measures -----------------------------------------------------------------------
    @staticmethod
    def _energy_sum(e):
        diss = sum(float(e[k]) for k in e if k.startswith("dissipated_"))
        return float(e["kinetic_J"]) + float(e["elastic_J"]) + diss - float(e["boundary_work_J"])

    def _volume(self, sim):
        if self.walls:
            zb, zt = sim.wall_positions_m()[:2]
            return self.info["area_m2"] * (zt - zb)
        return float(sim.volume_m3)

    def _cube(self, x):
        if not self.walls:
            return np.ones(len(x), dtype=bool)
        return in_box(x, np.asarray(self.info["cube_lo_m"]), np.asarray(self.info["cube_hi_m"]))

    def _stress(self, sim):
        """Love-Weber of the cube (periodic: of the whole cell), from the last force evaluation: the
        same at output 0, straight after the specimen's state is restored, as after a step."""
        if self.walls:
            r = sim.region_stress(tuple(self.info["cube_lo_m"]), tuple(self.info["cube_hi_m"]), fractional=False)
        else:
            r = sim.region_stress((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), fractional=True)
        s = np.asarray(r["stress_Pa"])
        return 0.5 * (s + s.T)

    def measure(self, sim):
        c, st, info = self.cfg, self.st, self.info
        t = float(sim.time_s) - st["t0_s"]
        x = np.asarray(sim.positions_m)
        H = np.asarray(sim.cell_H_m)
        du = M.unwrap_step(x, np.asarray(st["x_prev"]), H, sim.periodic)
        u = np.asarray(st["u"]) + du
        mask = self._cube(x)
        s = self._stress(sim)
        p = float(np.trace(s) / 3)
        sp = np.linalg.eigvalsh(s)
        if self.walls:
            g = (float(sim.wall_points_m()[BOTTOM][0]) - st["wall_x0_m"]) / info["height_m"]
            w = sim.wall_stresses()[TOP]
            tau_w = float(np.asarray(w["force_on_wall_N"])[0]) / info["area_m2"]
            sv_w = float(w["normal_stress_Pa"])
            rate = gamma_of(c, t)[1]
        else:
            g, rate = gamma_of(c, t)
            tau_w, sv_w = float(s[2, 0]), float(s[2, 2])
        con, wts = M.cube_contacts(sim, mask)
        F, fs, fr = M.cube_fabric(con, wts)
        de = M.strain_increment(np.asarray(st["x_prev"]), du, mask)
        phid, phi1, phi3, a_de, a_s, a_zx = M.fabric_row(F, s, de)
        cs = sim.contact_stats()
        n = float(cs["n_particles"])
        e = sim.energy()
        bw = float(e["boundary_work_J"])
        err = (self._energy_sum(e) - st["e0_J"]) / max(abs(bw), st["elastic0_J"], 1e-300)
        diss = sum(float(e[k]) for k in e if k.startswith("dissipated_"))
        I = abs(rate) * C.diameter_m * math.sqrt(C.density_kg_m3 / p) if p > 0 else float("inf")
        row = [t, t * (c["frequency_hz"] or 0.0), float(sim.step_count - st["step0"]), g, rate,
               s[2, 0] / 1e3, p / 1e3, s[2, 2] / 1e3, 0.5 * (s[0, 0] + s[1, 1]) / 1e3, (sp[-1] - sp[0]) / 1e3,
               tau_w / 1e3, sv_w / 1e3, float(cs["Z"]), float(cs["Zm"]), cs["n0"] / n, cs["n1"] / n, fs, fr,
               phid, phi1, phi3, a_de, a_s, a_zx, I, float(cs["mean_overlap_ratio"]), float(cs["max_overlap_ratio"]),
               float(cs["n_contacts"]), float(mask.sum()), self._volume(sim) / st["V0_m3"] - 1.0,
               float(e["kinetic_J"]), float(e["elastic_J"]), diss, bw, err]
        # the layers: velocity along x (the cell's affine part included for the periodic cell)
        v = np.asarray(sim.velocities_m_per_s)
        if not self.walls:
            v = v + x @ np.asarray(sim.velocity_gradient_per_s).T
        r = np.asarray(sim.radii_m)
        vl, ul, phil = M.layer_profiles(x, r, v[:, 0], u[:, 0], info["z_lo_m"], info["z_hi_m"], info["area_m2"],
                                        c["n_layers"])
        st["layers"].append([vl.tolist(), ul.tolist(), phil.tolist()])
        st["x_prev"], st["u"] = x.tolist(), u.tolist()
        self._snapshots(sim, x, r, mask, con, wts, g, t)
        return row

    def _snapshots(self, sim, x, r, mask, con, wts, g, t):
        c, st, info = self.cfg, self.st, self.info
        k = len(st["layers"]) - 1
        if c["programme"] == "monotonic":
            tag_rose = k == 0 or any(abs(g - gs) < 0.5 * c["output_strain"] for gs in ROSE_STRAINS)
            tag_dc = k == 0 or abs(g * 10 - round(g * 10)) < 0.5 * c["output_strain"] * 10
            tag_map = False
        else:
            per = c["outputs_per_cycle"]
            end = k % per == 0
            tag_rose = k == 0 or (end and k // per in (1, int(c["cycles"])))
            tag_dc = end
            tag_map = k > 0 and end and k // per == MAP_CYCLE
        if tag_rose:
            st["roses"].append(dict(gamma=g, t_s=t, output=k, rose=M.cube_rose(con, wts)))
        if tag_dc:
            st["dc"].append(dict(gamma=g, t_s=t, output=k, cycle=t * (c["frequency_hz"] or 0.0),
                                 D_c=M.centroid_distance(sim, mask, info["r50_m"])))
        if tag_map:
            st["maps"].append(dict(gamma=g, t_s=t, output=k, what=f"end of cycle {MAP_CYCLE}",
                                   phi=M.volume_fraction_map(x, r, info["z_lo_m"], info["z_hi_m"], info["width_m"],
                                                             info["area_m2"], info["d_m"]).tolist()))

    def after_output(self, sim, k, rows, stop):
        c, st, row = self.cfg, self.st, rows[-1]
        p = row[COL["p_kPa"]]
        if c["programme"] == "cyclic":
            if st["liquefied_cycle"] is None and p < c["liquefaction_p_kPa"]:
                st["liquefied_cycle"] = row[COL["cycle"]]
            st["cycle_p_max_kPa"] = max(st["cycle_p_max_kPa"], p)

    def stop_reason(self, sim, k, rows):
        """Cyclic: complete liquefaction, p' of the cube below the threshold for a whole cycle."""
        c, st = self.cfg, self.st
        if c["programme"] != "cyclic" or k % c["outputs_per_cycle"] != 0:
            return None
        full, st["cycle_p_max_kPa"] = st["cycle_p_max_kPa"], 0.0
        return "liquefied_complete" if full < c["liquefaction_p_kPa"] else None

    def progress(self, sim, row):
        return (f"gamma {100 * row[COL['gamma']]:7.2f} %  tau {row[COL['tau_kPa']]:7.2f} kPa  p' "
                f"{row[COL['p_kPa']]:7.2f} kPa  Z {row[COL['Z']]:.2f}  I {row[COL['I']]:.1e}")

    def finish(self, outdir, result):
        from studies.campaign2 import outputs
        sim, info = result.sim, self.info
        x, r = np.asarray(sim.positions_m), np.asarray(sim.radii_m)
        self.st["maps"].append(dict(gamma=result.rows[-1][COL["gamma"]], t_s=result.rows[-1][COL["t_s"]],
                                    output=result.outputs, what=f"end of the run ({result.stop})",
                                    phi=M.volume_fraction_map(x, r, info["z_lo_m"], info["z_hi_m"], info["width_m"],
                                                              info["area_m2"], info["d_m"]).tolist()))
        return outputs.write_run(Path(outdir), self.cfg, self.info, self.st, result, figures=self.figures)


def schedule(cfg):
    if cfg["programme"] == "monotonic":
        T = cfg["output_strain"] / cfg["rate_per_s"]
        n, reason = int(round(cfg["amplitude"] / cfg["output_strain"])), "strain_target"
    else:
        T = 1.0 / (cfg["frequency_hz"] * cfg["outputs_per_cycle"])
        n, reason = int(round(cfg["cycles"] * cfg["outputs_per_cycle"])), "max_cycles"
    return runner.Schedule(interval_s=T, max_outputs=n, limit_reason=reason, checkpoint_every=10,
                           checkpoint_wall_s=300.0, max_wall_s=cfg["max_wall_s"], progress_interval_s=10 * T)


def scene_info(sim, specimen, sha, periodic=False):
    """Geometry the study needs: height, section, cube, layer range, R_50."""
    H = np.asarray(sim.cell_H_m)
    r = np.asarray(sim.radii_m)
    if periodic:
        z_lo, z_hi = 0.0, float(H[2, 2])
        lo, hi = np.zeros(3), np.diag(H).copy()
    else:
        z_lo, z_hi = sorted(float(z) for z in sim.wall_positions_m()[:2])
        lo, hi = cube_bounds(sim)
    return dict(specimen=str(specimen), specimen_sha=sha, height_m=z_hi - z_lo, z_lo_m=z_lo, z_hi_m=z_hi,
                width_m=float(H[0, 0]), area_m2=float(H[0, 0] * H[1, 1]), cube_lo_m=[float(v) for v in lo],
                cube_hi_m=[float(v) for v in hi], r50_m=float(np.median(r)), d_m=C.diameter_m,
                n_particles=int(len(r)))


def shear_simulation(cfg, quiet=False):
    """(sim, info) of the shear stage: the cached specimen of the configuration (made on first
    use), or cfg['specimen'], restored exactly, with the energy totals on, no gravity, and time,
    step count, accumulators and energy totals at zero."""
    import hashlib
    from studies import specimen as S
    from studies.campaign2 import specimen as SP
    walls = cfg["boundary"] == "walls"
    if cfg["specimen"]:
        path = Path(cfg["specimen"])
        spec, state = (SP.load_specimen_file if walls else SP.load_periodic_file)(path, cfg["young_Pa"])
    elif walls:
        path, spec, state = SP.walled_specimen(cfg["n_particles"], cfg["width_m"], cfg["young_Pa"], cfg["seed"],
                                               prep_mu=cfg["prep_mu"], threads=cfg["threads"], quiet=quiet)
    else:
        path, spec, state = SP.periodic_specimen(cfg["n_particles"], cfg["young_Pa"], cfg["seed"],
                                                 prep_mu=cfg["prep_mu"], threads=cfg["threads"], quiet=quiet)
    sim = S.load_simulation(path, threads=cfg["threads"], exact=True)
    o = sim.options
    o.energy, o.local_damping, o.gravity_m_per_s2 = True, 0.0, (0.0, 0.0, 0.0)
    sim.options = o
    sim.set_gravity((0.0, 0.0, 0.0))
    st = sim.get_state()          # shear starts at t = 0 with the totals at zero (the specimen's are its preparation's)
    st["time_s"], st["step_count"] = 0.0, 0
    for k in ("acc_scalars", "acc_strain", "acc_last_increment", "acc_last_stress_Pa", "energy_totals"):
        st[k] = np.zeros_like(np.asarray(st[k]))
    sim.set_state(st)
    sha = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    info = scene_info(sim, path, sha, periodic=not walls)
    info["specimen_record"] = (spec.provenance or {}).get("parameters") or {}
    return sim, info


def run_shear(cfg, out_root, resume="auto", figures=True, quiet=False, bridge=None):
    """Runs one configuration into out_root/<label>/; returns its summary."""
    sim, info = shear_simulation(cfg, quiet=quiet)
    if not quiet:
        print(f"[{cfg['label']}] {sim.n_particles} particles, dt = {float(sim.dt_s):.4g} s, height "
              f"{info['height_m'] * 1e3:.2f} mm; {'; '.join(cfg['notes']) or 'thesis rate and size'}", flush=True)
    res = runner.run(sim, ShearStudy(cfg, info, figures), Path(out_root) / cfg["label"], schedule(cfg),
                     resume=resume, quiet=quiet, bridge=bridge)
    return res.summary
