"""A campaign-1 path as a LAMMPS input deck: the run's own specimen, the mapped law of
studies.interop.lammps, and the path's F(t) as `fix deform` with variable lengths and tilts.

    /usr/bin/python3 -m studies.interop.lammps_path export --path Rayleigh_RSN1 --e 0.79 --out DIR
    /usr/bin/python3 -m studies.interop.lammps_path run DIR [--ranks 2]   # lmp, then read back
    /usr/bin/python3 -m studies.interop.lammps_path read DIR              # a run made elsewhere (srun)
    /usr/bin/python3 -m studies.interop.lammps_path engine DIR [--with-history]   # engine_ext, same path
    /usr/bin/python3 -m studies.interop.lammps_path compare DIR/<label> DIR/engine_ext/<label> ...

Axes. The engine prescribes F = [[exp(a), 0, g_zx], [g_xy, 1, g_yz], [0, 0, exp(-a)]] on the
consolidated cell (studies.campaign1.paths); g_xy tilts the cell's x vector towards y, which
LAMMPS's cell (a along x, b in the xy plane) cannot hold. The deck therefore runs the mirror
image with LAMMPS axes (X, Y, Z) = engine (y, x, z): then H = F H0 is upper-triangular, with
lx = Ly0, ly = Lx0 exp(a), lz = Lz0 exp(-a), xy = g_xy Lx0, xz = g_yz Lz0, yz = g_zx Lz0.
Velocities map as vectors, spins as axial vectors (omega_L = -P omega: the swap has det -1);
the law is mirror-symmetric, so the mirrored run is the same physics. Everything read back is
mapped to engine axes again (studies.interop.lammps_readback). The engine moves its cell by step
maps F(t + dt) F(t)^-1, so its cell is F(t) F(0)^-1 H0; so is the deck's (this differs from F
only without a ramp, where a cosine component would start at its amplitude).

Streaming. As in the cross-check (lammps.cycle_deck), the imposed field enters the contact
velocities: `remap v`, velocities started on u = L (x - x_c) (L = dF/dt F^-1, x_c the box
centre, which fix deform keeps fixed), and the force m (dL/dt (x - x_c) + L v) that keeps the
peculiar velocity on m dv'/dt = F. Where the amplitude ramp ends, L jumps; the deck applies the
jump to the velocities there, as the engine's affine velocity jumps while its fluctuating one
does not.

Per step, as the engine's accumulators: W = -int sigma:D dt (trapezoidal over steps, from
`fix ave/time ... ave running`) and eps*_eqv = int sqrt(4/3 a_dot^2 + (L10^2 + L12^2 + L02^2)/3)
dt (Eq. 4.18 for this F). Liquefaction: `fix halt` at p' < the run's threshold after the first
quarter cycle, every step. Contacts: a local dump (ids, distance, normal force, |F_t|, rolling
force, branch vector) every `contacts_every` outputs and at the end, for Z, Zm, the fabric and
the roses.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from studies.interop import lammps
from studies.interop.lammps_export import (CONTACTS, CONTACTS_FINAL, DATA, DECK, MANIFEST, PERM, THERMO,  # noqa: F401
                                           velocity_gradient)

# the deck's own differences besides the law's (lammps.LAW_DIFFERENCES)
DECK_DIFFERENCES = [
    ("contact history at the start", "the consolidated specimen's tangential springs and rolling moments",
     "none: a LAMMPS data file holds no pair history, so every spring starts at zero"),
    ("axes", "engine x, y, z", "mirror image, LAMMPS X, Y, Z = engine y, x, z (upper-triangular cell)"),
    ("cell update", "F(t) and the affine velocity at the step's own time",
     "fix deform sets the box at the end of each step: forces see the box of the step before"),
    ("affine velocity", "enters the contact velocity exactly (fluctuating velocity integrated)",
     "absolute velocity integrated, kept on the streaming profile by the force m (dL/dt x + L v) with the "
     "half-step v of velocity Verlet"),
]


class DeckExportError(ValueError):
    """A scene or configuration that the deck cannot represent."""


def _wave(A, phase, f):
    """(value, d/dt, d2/dt2) expressions of A r(t) sin(w t + phase), r the ramp (v_r, v_rd)."""
    w = 2.0 * math.pi * f
    s, c = f"sin({w:.17g}*time+{phase:.17g})", f"cos({w:.17g}*time+{phase:.17g})"
    return (f"{A:.17g}*v_r*{s}", f"{A:.17g}*(v_rd*{s}+v_r*{w:.17g}*{c})",
            f"{A:.17g}*(2.0*v_rd*{w:.17g}*{c}-v_r*{w * w:.17g}*{s})")


def _check_scene(cfg, spec=None):
    walled = cfg.get("boundary", "periodic") != "periodic" or (
        spec is not None and (not all(spec.periodic) or len(getattr(spec, "walls", None) or ())))
    if walled:
        raise DeckExportError(
            "boundary: the LAMMPS deck takes a periodic specimen only; the box of six deforming frictionless "
            "walls (boundary 'box', or a specimen with walls) has no LAMMPS form (fix wall/gran walls are flat "
            "planes along the axes that cannot follow a tilting cell face)")
    if spec is None:
        return
    H0 = np.asarray(spec.cell_H_m, float)
    if np.abs(H0 - np.diag(np.diag(H0))).max() > 1e-12 * H0.max():
        raise DeckExportError("cell_H_m: the consolidated cell must be orthogonal (a K0 specimen is); got a tilted one")


def path_deck(cfg, law, dt_s, H0_eng, n_steps, n_out, p_liq_Pa, contacts_every=1, jump=None, rolling=True,
              twisting=True) -> str:
    """The input script of a path (cfg from studies.campaign1.config.run_config). n_out: steps per
    output (output k at step round(k n_out), as the study runner takes them); jump: (step, dL in
    LAMMPS axes) of the ramp's end, or None."""
    f, R = cfg["frequency_hz"], cfg["ramp_cycles"]
    amp, ph = cfg["amplitudes"], cfg["phases_rad"]
    Lx0, Ly0, Lz0 = (float(H0_eng[k, k]) for k in range(3))
    lines = [f"# campaign-1 path {cfg['path']} at e = {cfg['e_label']:g} ({cfg['label']}), f = {f:g} Hz, "
             f"ramp {R:g} cycles, amplitudes {json.dumps(amp)}, phases {json.dumps(ph)} rad",
             "# written by studies/interop/lammps_path.py; LAMMPS axes X, Y, Z = engine y, x, z (mirror image)",
             "# where LAMMPS's law and this deck differ from the thesis's, term by term:"]
    lines += [f"#   {t}: thesis/engine_ext: {a}; LAMMPS: {b}" for t, a, b in lammps.LAW_DIFFERENCES + DECK_DIFFERENCES]
    lines += lammps._setup(law, DATA, dt_s, rolling=rolling, twisting=twisting)
    ramp = ("variable r equal 1.0", "variable rd equal 0.0") if R <= 0 else (
        f"variable r equal (time*{f:.17g}<{R:.17g})*time*{f / R:.17g}+(time*{f:.17g}>={R:.17g})",
        f"variable rd equal (time*{f:.17g}<{R:.17g})*{f / R:.17g}")
    lines += list(ramp)
    for var, name, key in (("a", "eps", "pure_shear"), ("G", "gxy", "gxy"), ("Y", "gyz", "gyz"), ("C", "gzx", "gzx")):
        v, vd, vdd = _wave(float(amp[name]), float(ph.get(key, 0.0)), f) if amp[name] else ("0.0",) * 3
        lines += [f"variable {var} equal {v}", f"variable {var}d equal {vd}", f"variable {var}dd equal {vdd}"]
    lines += [
        "variable eA equal exp(v_a)", "variable eB equal exp(-v_a)",
        "# L = dF/dt F^-1 in engine axes (det F = 1) and its time derivative",
        "variable L00 equal v_ad", "variable L02 equal v_eA*(v_Cd-v_ad*v_C)",
        "variable L10 equal v_Gd*v_eB", "variable L12 equal v_eA*v_Yd-v_Gd*v_C",
        "variable L00d equal v_add",
        "variable L02d equal v_eA*v_ad*(v_Cd-v_ad*v_C)+v_eA*(v_Cdd-v_add*v_C-v_ad*v_Cd)",
        "variable L10d equal v_Gdd*v_eB-v_Gd*v_eB*v_ad",
        "variable L12d equal v_eA*v_ad*v_Yd+v_eA*v_Ydd-v_Gdd*v_C-v_Gd*v_Cd",
        # LAMMPS axes: X = engine y, Y = engine x, Z = engine z; centre (Y0, Z0) kept by fix deform
        f"variable uX atom v_L10*(y-{Lx0 / 2:.17g})+v_L12*(z-{Lz0 / 2:.17g})",
        f"variable uY atom v_L00*(y-{Lx0 / 2:.17g})+v_L02*(z-{Lz0 / 2:.17g})",
        f"variable uZ atom -v_L00*(z-{Lz0 / 2:.17g})",
        f"variable fX atom mass*(v_L10d*(y-{Lx0 / 2:.17g})+v_L12d*(z-{Lz0 / 2:.17g})+v_L10*vy+v_L12*vz)",
        f"variable fY atom mass*(v_L00d*(y-{Lx0 / 2:.17g})+v_L02d*(z-{Lz0 / 2:.17g})+v_L00*vy+v_L02*vz)",
        f"variable fZ atom mass*(-v_L00d*(z-{Lz0 / 2:.17g})-v_L00*vz)",
        "velocity all set v_uX v_uY v_uZ sum yes units box",
        "fix integrate all nve/sphere",
        "fix stream all addforce v_fX v_fY v_fZ",
    ]
    dims = []
    if amp["eps"]:
        lines += [f"variable dly equal {Lx0:.17g}*(v_eA-1.0)", f"variable rly equal {Lx0:.17g}*v_eA*v_ad",
                  f"variable dlz equal {Lz0:.17g}*(v_eB-1.0)", f"variable rlz equal -{Lz0:.17g}*v_eB*v_ad"]
        dims += ["y variable v_dly v_rly", "z variable v_dlz v_rlz"]
    # The engine moves the cell by step maps F(t + dt) F(t)^-1, so its cell is F(t) F(0)^-1 H0: without
    # a ramp a cosine component does not start at its amplitude. The tilts of F F0^-1 (F0: the shears
    # at t = 0; a(0) = 0 always): xy = G - G0, xz = Y - Y0 - C0 (G - G0), yz = C - C0 exp(a).
    from studies.campaign1.paths import deformation_formula
    F0 = deformation_formula(amp, f, R, 0.0)
    G0, Y0, C0 = F0[1, 0], F0[1, 2], F0[0, 2]
    tilts = (("xy", "gxy", Lx0, f"v_G-{G0:.17g}", "v_Gd"),
             ("xz", "gyz", Lz0, f"v_Y-{Y0:.17g}-{C0:.17g}*(v_G-{G0:.17g})", f"v_Yd-{C0:.17g}*v_Gd"),
             ("yz", "gzx", Lz0, f"v_C-{C0:.17g}*v_eA", f"v_Cd-{C0:.17g}*v_eA*v_ad"))
    for tilt, name, Lref, value, rate in tilts:
        if not amp[name] and not (tilt == "xz" and C0 and amp["gxy"]):
            continue
        lines += [f"variable d{tilt} equal {Lref:.17g}*({value})", f"variable r{tilt} equal {Lref:.17g}*({rate})"]
        dims.append(f"{tilt} variable v_d{tilt} v_r{tilt}")
    lines += [f"fix path all deform 1 {' '.join(dims)} remap v flip no"]
    lines += lammps._STRESS[:1] + [
        "compute ca all contact/atom", "compute ncont all reduce sum c_ca",
        # -sigma:D (compression-positive sigma, engine axes: s00 = P_YY, s01 = P_YX, s02 = P_YZ, s12 = P_XZ)
        "variable Wr equal -(v_L00*(c_stress[2]-c_stress[3])+v_L10*c_stress[4]+v_L02*c_stress[6]+v_L12*c_stress[5])",
        "variable er equal sqrt(4.0/3.0*v_L00^2+(v_L10^2+v_L12^2+v_L02^2)/3.0)",
        "fix acc all ave/time 1 1 1 v_Wr v_er ave running",
        "variable pm equal (c_stress[1]+c_stress[2]+c_stress[3])/3.0",
        f"variable pchk equal (time<{0.25 / f:.17g})*1e300+v_pm",
        f"fix liq all halt 1 v_pchk < {p_liq_Pa:.17g} error soft message yes",
        "compute pl all pair/local dist force p4 p8 p10 p11 p12 cutoff radius",
        "compute pp all property/local patom1 patom2 cutoff radius",
        # outputs at step round(k n_out), the runner's steps (the next one from the step now)
        f"variable nout equal round((round(step/{n_out:.17g})+1)*{n_out:.17g})",
        f"variable ndump equal round((round(step/{n_out * contacts_every:.17g})+1)*{n_out * contacts_every:.17g})",
        f"dump contacts all local {max(1, int(round(n_out * contacts_every)))} {CONTACTS} c_pp[1] c_pp[2] c_pl[*]",
        "dump_modify contacts format float %.9g every v_ndump",
        "thermo_style custom " + " ".join(THERMO), "thermo_modify format float %.12e",
        "thermo v_nout",
    ]
    if jump is not None and 0 < jump[0] < n_steps:
        k, dL = jump
        c = (Ly0 / 2, Lx0 / 2, Lz0 / 2)       # the centre in LAMMPS axes
        xs = ("x", "y", "z")
        for i, name in enumerate(("jX", "jY", "jZ")):
            terms = [f"{dL[i, j]:.17g}*({xs[j]}-{c[j]:.17g})" for j in range(3) if dL[i, j] != 0.0]
            lines.append(f"variable {name} atom {'+'.join(terms) or '0.0'}")
        lines += [f"run {k} start 0 stop {n_steps}",
                  f'if "$(step) < {k}" then "jump SELF finished"',
                  "# the end of the amplitude ramp: the affine velocity jumps, the fluctuating one does not",
                  "velocity all set v_jX v_jY v_jZ sum yes units box",
                  f"run {n_steps - k} start 0 stop {n_steps}"]
    else:
        lines.append(f"run {n_steps}")
    # the contacts of the last step (a halt step is no multiple of the dump interval): one more force
    # evaluation at the same positions (it adds one step's increment to the tangential springs)
    # (a soft halt forces the timer's timeout, which would end that run 0 at once: reset it)
    lines += ["label finished", "timer timeout off", "undump contacts", f"dump final all local 1 {CONTACTS_FINAL} c_pp[1] c_pp[2] c_pl[*]",
              "dump_modify final format float %.9g", "run 0 post no"]
    return "\n".join(lines) + "\n"


def _to_lammps(v, axial=False):
    v = np.asarray(v, float)[:, list(PERM)]
    return -v if axial else v


def export(cfg, outdir, tile=1, contacts_every=1, cycles=None, quiet=False, rolling=True, twisting=True,
           mu=None) -> dict:
    """Writes DIR/specimen.data, DIR/in.path and DIR/export.json for a campaign-1 run
    configuration; the specimen (made on first use) and dt are the engine run's own. tile > 1
    replicates the periodic specimen tile times along each axis. rolling=False drops the
    rolling and twisting springs, twisting=False the twisting one, mu overrides the Coulomb coefficient (terms switched off for
    the cross-check, verify/crosslammps_path.py). Returns the manifest."""
    from studies.specimen import format as specimen_format
    from studies.campaign1.specimens import make_simulation, run_specimen, specimen_void_ratio
    from studies.core.parameters import campaign
    tile = int(tile)
    if not 1 <= tile <= 20:
        raise DeckExportError(f"tile must be an integer in [1, 20], got {tile}")
    if int(contacts_every) < 1:
        raise DeckExportError(f"contacts_every must be an integer >= 1 (outputs), got {contacts_every}")
    _check_scene(cfg)
    spec, state, spec_path = run_specimen(cfg, quiet)
    _check_scene(cfg, spec)
    sim = make_simulation(spec, state, 1)
    x, v, w = (np.asarray(a, float) for a in (sim.positions_m, sim.velocities_m_per_s, sim.spins_rad_per_s))
    r = np.asarray(sim.radii_m, float)
    H0 = np.asarray(sim.cell_H_m, float)
    if tile > 1:
        shifts = np.array([[i, j, k] for i in range(tile) for j in range(tile) for k in range(tile)], float) @ H0.T
        x = (x[None, :, :] + shifts[:, None, :]).reshape(-1, 3)
        v, w, r = np.tile(v, (len(shifts), 1)), np.tile(w, (len(shifts), 1)), np.tile(r, len(shifts))
        H0 = H0 * tile
    dt = float(sim.dt_s)
    f = cfg["frequency_hz"]
    max_cycles = float(cycles if cycles is not None else cfg["max_cycles"])
    n_steps = int(math.ceil(max_cycles / (f * dt) - 1e-9))
    n_out = cfg["output_interval_s"] / dt
    if n_out < 1:
        raise DeckExportError(f"output_interval_s = {cfg['output_interval_s']:g} s is shorter than one step ({dt:.4g} s)")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    C = campaign(1)
    mat = dict(young_Pa=C.young_Pa, density_kg_m3=C.density_kg_m3, mu=C.mu if mu is None else float(mu),
               mu_rolling=C.mu_rolling,
               restitution=C.restitution, stiffness_ratio=C.stiffness_ratio)
    law = lammps.lammps_law(mat, 2.0 * float(r[0]))
    jump = None
    R = cfg["ramp_cycles"]
    if R > 0 and R / f < n_steps * dt:
        k = int(round(R / (f * dt)))
        t = k * dt
        dL = (velocity_gradient(cfg["amplitudes"], cfg["phases_rad"], f, R, t, ramp_rate=0.0)
              - velocity_gradient(cfg["amplitudes"], cfg["phases_rad"], f, R, t, ramp_rate=f / R))
        jump = (k, dL[np.ix_(PERM, PERM)])
    H0_L = H0[np.ix_(PERM, PERM)]
    lammps.write_data(outdir / DATA, x[:, list(PERM)], r, H0_L, C.density_kg_m3,
                      velocities_m_per_s=_to_lammps(v), spins_rad_per_s=_to_lammps(w, axial=True))
    text = path_deck(cfg, law, dt, H0, n_steps, n_out, cfg["liquefaction_p_Pa"], contacts_every, jump, rolling,
                     rolling and twisting)
    (outdir / DECK).write_text(text)
    man = dict(config=cfg, max_cycles=max_cycles, tile=tile, rolling=bool(rolling),
               twisting=bool(rolling and twisting), mu=mat["mu"], n_particles=len(r), n_particles_specimen=int(sim.n_particles),
               dt_s=dt, n_steps=n_steps, steps_per_output=n_out, contacts_every_outputs=int(contacts_every),
               ramp_end_step=None if jump is None else jump[0], cell_H0_m_engine=H0.tolist(), perm=list(PERM),

               specimen_file=str(spec_path), specimen_sha256=specimen_format.read_meta(str(spec_path))["checksum"]["hexdigest"],
               e_specimen=specimen_void_ratio(spec), law=law,
               law_differences=[dict(term=t, thesis=a, lammps=b) for t, a, b in lammps.LAW_DIFFERENCES + DECK_DIFFERENCES],
               thermo_columns=list(THERMO), conventions="SI; stresses compression-positive; thermo in LAMMPS axes "
                                                       "(X, Y, Z = engine y, x, z)")
    (outdir / MANIFEST).write_text(json.dumps(man, indent=1, sort_keys=True))
    return man


def specimen_from_deck(outdir) -> dict:
    """The deck's specimen in engine axes (positions_m, radii_m, velocities_m_per_s,
    spins_rad_per_s, cell_H_m), read back from its data file: what engine_ext runs to be
    compared with the deck on the same state."""
    outdir = Path(outdir)
    man = json.loads((outdir / MANIFEST).read_text())
    lines = (outdir / DATA).read_text().splitlines()
    n = man["n_particles"]
    k = lines.index("Atoms # sphere") + 2
    atoms = np.array([ln.split() for ln in lines[k:k + n]], float)
    kv = lines.index("Velocities") + 2
    vel = np.array([ln.split() for ln in lines[kv:kv + n]], float)
    inv = list(PERM)                                        # the swap is its own inverse
    return dict(positions_m=atoms[:, 4:7][:, inv], radii_m=0.5 * atoms[:, 2], velocities_m_per_s=vel[:, 1:4][:, inv],
                spins_rad_per_s=-vel[:, 4:7][:, inv], cell_H_m=np.asarray(man["cell_H0_m_engine"]), manifest=man)


def engine_simulation(outdir, threads=1, perturb=0.0):
    """engine_ext on the deck's own specimen and law variant (the springs at zero, as the deck
    starts), with the path's controller set; perturb > 0 moves each position by a relative
    uniform perturbation of that size (seed 11), for the engine's own divergence floor."""
    import engine_ext as ee
    from studies.campaign1.config import CAMPAIGN, STEPS_PER_CYCLE_N
    from studies.campaign1.paths import make_strain_path
    d = specimen_from_deck(outdir)
    man, cfg = d["manifest"], d["manifest"]["config"]
    x = d["positions_m"]
    if perturb:
        x = x * (1.0 + perturb * np.random.default_rng(11).uniform(-1, 1, x.shape))
    opt = ee.options(rolling=man.get("rolling", True), twisting=man.get("twisting", True), local_damping=0.0,
                     threads=int(threads))
    sim = ee.simulation(x, d["radii_m"], d["cell_H_m"], material=CAMPAIGN.material(mu=man.get("mu")), options=opt,
                        steps_per_cycle_N=STEPS_PER_CYCLE_N)
    sim.velocities_m_per_s = d["velocities_m_per_s"]
    sim.spins_rad_per_s = d["spins_rad_per_s"]
    sim.set_strain_path(make_strain_path(cfg["amplitudes"], cfg["frequency_hz"], cfg["ramp_cycles"], 0.0,
                                         cfg["liquefaction_p_Pa"]))
    return sim


def run(outdir, ranks=1, timeout_s=36000, out=None, figures=True, quiet=False) -> dict:
    """Runs the exported deck with lmp (mpirun for ranks > 1) and reads it back into the
    campaign's run folder (default DIR/<label>); returns the summary."""
    from studies.interop import lammps_readback
    outdir = Path(outdir)
    if not (outdir / DECK).exists():
        raise FileNotFoundError(f"{outdir / DECK}: no exported deck here (run 'export' first)")
    res = lammps.run_deck(outdir, (outdir / DECK).read_text(), ranks=ranks, timeout_s=timeout_s, name=DECK)
    return lammps_readback.write_run(outdir, res, out=out, figures=figures, quiet=quiet)


def main(argv=None):
    from studies.campaign1.config import run_config
    ap = argparse.ArgumentParser(prog="python3 -m studies.interop.lammps_path", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    ex = sub.add_parser("export", help="write the deck of one campaign-1 path")
    ex.add_argument("--path", required=True)
    ex.add_argument("--e", type=float, default=0.79)
    ex.add_argument("--mode", default="quick", choices=("quick", "reference"))
    ex.add_argument("--n", type=int, default=None, help="particles of the specimen (before tiling)")
    ex.add_argument("--frequency", type=float, default=None)
    ex.add_argument("--cycles", type=float, default=None, help="cycles to run at most (default: the mode's)")
    ex.add_argument("--ramp-cycles", type=float, default=None)
    ex.add_argument("--tile", type=int, default=1, help="periodic replication per axis (N times tile^3)")
    ex.add_argument("--contacts-every", type=int, default=1, help="outputs between contact dumps")
    ex.add_argument("--cache", default=None, help="specimen cache (default results/specimens)")
    ex.add_argument("--boundary", default="periodic")
    ex.add_argument("--out", required=True)
    rn = sub.add_parser("run", help="run an exported deck with lmp and read it back")
    rn.add_argument("dir")
    rn.add_argument("--ranks", type=int, default=1)
    rn.add_argument("--no-figures", action="store_true")
    rd = sub.add_parser("read", help="read back a deck run elsewhere (DIR/log.lammps, e.g. from srun lmp -in in.path)")
    rd.add_argument("dir")
    rd.add_argument("--no-figures", action="store_true")
    en = sub.add_parser("engine", help="the same path on engine_ext, from the same specimen, into DIR/engine_ext "
                                       "(springs at zero, as the deck starts) or DIR/engine_ext_history")
    en.add_argument("dir")
    en.add_argument("--with-history", action="store_true", help="keep the specimen's springs (the campaign's run)")
    cp = sub.add_parser("compare", help="figure of the LAMMPS stress path beside engine_ext's")
    cp.add_argument("lammps_run")
    cp.add_argument("engine_run", nargs="+")
    cp.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    try:
        if a.cmd == "export":
            kw = dict(mode=a.mode, frequency_hz=a.frequency, n=a.n, cache_dir=a.cache, boundary=a.boundary)
            if a.ramp_cycles is not None:
                kw["ramp_cycles"] = a.ramp_cycles
            cfg = run_config(a.path, a.e, **kw)
            man = export(cfg, a.out, tile=a.tile, contacts_every=a.contacts_every, cycles=a.cycles)
            print(f"[lammps] {a.out}/{DECK}: {man['n_particles']} spheres, {man['n_steps']} steps of {man['dt_s']:.4g} s, "
                  f"output every {man['steps_per_output']:.6g} steps")
        elif a.cmd == "run":
            if a.ranks < 1:
                raise ValueError(f"--ranks must be >= 1, got {a.ranks}")
            s = run(a.dir, ranks=a.ranks, figures=not a.no_figures)
            print(f"[lammps] {s['label']}: {s['stop_reason']}, cycles {s['cycles_run']:.3f}, "
                  f"{s['lammps']['particle_steps_per_s'] / 1e6:.3g} M particle-steps/s on {s['lammps']['ranks']} rank(s)")
        elif a.cmd == "engine":
            from studies.campaign1.run import run_path
            man = json.loads((Path(a.dir) / MANIFEST).read_text())
            from studies.core.parameters import campaign
            if man["tile"] != 1 or not man.get("twisting", True) or man.get("mu") != campaign(1).mu:
                raise ValueError("engine: the deck is tiled or has terms switched off; only a plain export runs here")
            cfg = dict(man["config"], max_cycles=man["max_cycles"])
            out = Path(a.dir) / ("engine_ext_history" if a.with_history else "engine_ext")
            s = run_path(cfg, out, resume="never", initial_history=a.with_history)
            print(f"[engine_ext] {out / cfg['label']}: {s['stop_reason']}, cycles {s['cycles_run']:.3f}")
        elif a.cmd == "read":
            from studies.interop import lammps_readback
            s = lammps_readback.write_run(a.dir, lammps.log_result(Path(a.dir) / "log.lammps"), figures=not a.no_figures)
            print(f"[lammps] {s['label']}: {s['stop_reason']}, cycles {s['cycles_run']:.3f}")
        else:
            from studies.interop import lammps_readback
            p = lammps_readback.compare_figure(a.lammps_run, a.engine_run, a.out)
            print(f"[lammps] wrote {p}")
    except (ValueError, FileNotFoundError, lammps.LammpsRunError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
