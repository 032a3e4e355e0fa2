"""Campaign 2's walled specimen, prepared as the thesis prepared it (ch. 5): periodic in x and y,
rigid walls top and bottom (E = 1e11 Pa, frictionless during consolidation), poured under
g = 9.81 m/s², compressed vertically under K0 (the periodic section is fixed, the top wall is
a stress servo) until p' = 100 kPa in the measurement cube, then g set to 0 and the servo
converged again. The specimen is cached as a dem-specimen file with its exact engine-state
sidecar, made once per (mode size, seed) and shared by every run of the campaign (yade-batch
rows wait on a lock while the first one builds it).

Preparation steps (every one recorded in the file's provenance):
1. a loose jittered lattice (spacing >= 1.1 d across and up, jitter 0.02 d), seeded;
2. pour: gravity on, the top wall far above, until the kinetic energy is below 1e-4 of its peak;
3. the top wall is brought down, clear of the particles, to half a diameter above the heap;
4. K0: the top wall's servo on sigma'_v, with the target corrected until the cube's p' is
   100 kPa within 1 %; 5. g = 0 and the servo converged once more.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

import engine_ext as ee

from studies import REPO_ROOT
from studies import specimen as S
from studies.campaign2.config import C, CUBE_M, P0_PA, STEPS_PER_CYCLE_N, material
from studies.core.parameters import PREPARATION_SKIN_FRACTION  # a specimen is a function of its key
from studies.specimen import first_use
from studies.specimen import format as specimen_format

PROCEDURE = "studies.campaign2.specimen (poured under g between two walls, K0 by the top wall's servo, g = 0)"
PROCEDURE_VERSION = 2                     # 2: the K0 target corrected only after a converged pass
K0_MAX_PASSES = 10
G_M_PER_S2 = 9.81
BOTTOM, TOP = 0, 1                        # wall indices
LATTICE_XY, LATTICE_Z, JITTER = 1.1, 1.1, 0.02    # x d: the jittered neighbours stay 1.06 d apart
POLY_FRACTION = 0.3                       # the polydisperse loose column's solid fraction
REST_FRACTION = 1e-4
INLET_DROP_RANGE_M = (0.0, 0.2)           # up to 2 m/s at landing: the overlap at impact stays < 1 % of d at E = 1e9
P_TOLERANCE = 0.01                        # |p'_cube / 100 kPa - 1|
SERVO = dict(max_speed_m_per_s=0.02, relaxation_steps=1000.0, stress_tolerance=3e-3, unbalanced_tolerance=0.01,
             hold_steps=300)
# one cache for the walled specimens of campaigns 2 and 3 and of the state search: the same recipe
# is the same file, so chapter 6's monodisperse specimen is chapter 5's (thesis section 6.2.1)
DEFAULT_CACHE = REPO_ROOT / "results" / "specimens" / "walled"


def log(msg, quiet=False):
    if not quiet:
        print(msg, flush=True)


def cube_bounds(sim, cube_m=CUBE_M):
    """(lo, hi) Cartesian corners of the measurement cube: centred between the walls and in the
    section; in a section no wider than the cube it spans the periodic width."""
    H = np.asarray(sim.cell_H_m)
    zb, zt = sorted(sim.wall_positions_m()[:2])
    zc = 0.5 * (zb + zt)
    lo, hi = np.zeros(3), np.zeros(3)
    for a in (0, 1):
        L = H[a, a]
        lo[a], hi[a] = (0.0, L) if L <= cube_m * (1 + 1e-9) else (0.5 * (L - cube_m), 0.5 * (L + cube_m))
    lo[2], hi[2] = zc - 0.5 * cube_m, zc + 0.5 * cube_m
    return lo, hi


def in_box(x, lo, hi):
    return np.all((x >= lo) & (x < hi), axis=1)


def void_ratios(sim, cube_m=CUBE_M):
    """(global e between the walls, e of the cube by particle centres), and the cube's particle count."""
    x, r = np.asarray(sim.positions_m), np.asarray(sim.radii_m)
    H = np.asarray(sim.cell_H_m)
    zb, zt = sorted(sim.wall_positions_m()[:2])
    vs = 4.0 / 3.0 * math.pi * r ** 3
    V = H[0, 0] * H[1, 1] * (zt - zb)
    lo, hi = cube_bounds(sim, cube_m)
    m = in_box(x, lo, hi)
    Vc = float(np.prod(hi - lo))
    return V / vs.sum() - 1.0, Vc / vs[m].sum() - 1.0, int(m.sum())


def cube_stress(sim, cube_m=CUBE_M):
    lo, hi = cube_bounds(sim, cube_m)
    s = np.asarray(sim.region_stress(tuple(lo), tuple(hi), fractional=False)["stress_Pa"])
    return 0.5 * (s + s.T)


def lattice(n, width_m, d, seed):
    m = max(1, int(math.floor(width_m / (LATTICE_XY * d))))
    a = width_m / m
    per = m * m
    layers = -(-n // per)
    ij = [(i, j) for i in range(m) for j in range(m)]
    x = np.array([((i + 0.5) * a, (j + 0.5) * a, 0.5 * d * 1.05 + k * LATTICE_Z * d)
                  for k in range(layers) for (i, j) in ij])[:n]
    rng = np.random.default_rng(seed)
    return x + rng.uniform(-JITTER, JITTER, x.shape) * d


def poly_cloud(diameters_m, width_m, seed, solid_fraction=POLY_FRACTION):
    """Non-overlapping positions of the given spheres (largest first) in an x-y periodic column of
    section width_m, at the given solid fraction, by seeded random sequential addition; z from the
    bottom wall up (a lattice as the monodisperse one would need 1.1 d_max spacing: a column far
    too tall)."""
    d = np.asarray(diameters_m, dtype=float)
    order = np.argsort(-d, kind="stable")
    height = float(np.sum(np.pi / 6 * d ** 3)) / (solid_fraction * width_m * width_m)
    rng = np.random.default_rng(seed)
    x = np.zeros((len(d), 3))
    placed = []
    for i in order:
        r = 0.5 * d[i]
        for _ in range(100000):
            c = np.array([rng.uniform(0, width_m), rng.uniform(0, width_m), rng.uniform(r * 1.05, height - r)])
            if placed:
                P = x[placed]
                dd = P - c
                dd[:, :2] -= width_m * np.round(dd[:, :2] / width_m)
                if np.any(np.einsum("ij,ij->i", dd, dd) < (0.5 * d[placed] + r) ** 2):
                    continue
            break
        else:
            raise RuntimeError(f"poly_cloud: no room for a sphere of d = {d[i] * 1e3:.3g} mm at solid fraction "
                               f"{solid_fraction:g}")
        x[i] = c
        placed.append(i)
    return x


def _run_until_rest(sim, chunk_s, max_s, min_s=0.0):
    peak, t0 = 0.0, float(sim.time_s)
    dt = float(sim.dt_s)
    while True:
        sim.run(int(round(chunk_s / dt)))
        ke = float(sim.energy()["kinetic_J"])
        peak = max(peak, ke)
        t = float(sim.time_s) - t0
        if (t >= min_s and ke < REST_FRACTION * peak) or t >= max_s:
            return dict(t_s=t, ke_ratio=ke / peak if peak > 0 else 0.0, at_rest=bool(ke < REST_FRACTION * peak))


def _servo(sim, target_Pa, max_s):
    sim.set_wall_servo(TOP, target_Pa, **SERVO)
    dt = float(sim.dt_s)
    done, reason = sim.run(int(round(max_s / dt)))
    sim.hold_wall(TOP)
    return reason == "servo_converged", done


def make(n, width_m, seed, young_Pa, prep_mu=None, threads=1, quiet=False, diameters_m=None, pour_young_Pa=None,
         inlet_drop_m=None):
    """(sim, record): the consolidated walled specimen (see the module's text). prep_mu: the
    particles' sliding friction during the pour and K0 (default: the study's 0.5, as the thesis);
    the study's is restored before g is set to 0. diameters_m: a polydisperse specimen's sizes
    (placed by poly_cloud); default n spheres of d = 1.8 mm on the jittered lattice.
    pour_young_Pa: pour at this softer E (and its longer step), then K0 at young_Pa (the pour's
    stresses are a few hundred Pa, where E hardly matters, and it is most of the steps).
    inlet_drop_m: the inlet's height h above the bed, given as the speed sqrt(2 g h) that a grain
    reaches falling h from rest: every grain of the loose column starts at it, downwards (the
    column's own collapse adds to it as before); default: the column at rest."""
    d, t_start = C.diameter_m, time.perf_counter()
    if diameters_m is None:
        x = lattice(n, width_m, d, seed)
        r = np.full(n, 0.5 * d)
    else:
        r = 0.5 * np.asarray(diameters_m, dtype=float)
        x = poly_cloud(2 * r, width_m, seed)
        d = float(2 * r.max())
    top0 = float(x[:, 2].max()) + d
    E_pour = young_Pa if pour_young_Pa is None else float(pour_young_Pa)
    Ew = E_pour * C.wall_young_Pa / C.young_Pa
    walls = [ee.plane_wall((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), young_Pa=Ew, mu=0.0, mu_rolling=0.0),
             ee.plane_wall((0.0, 0.0, top0), (0.0, 0.0, -1.0), young_Pa=Ew, mu=0.0, mu_rolling=0.0)]
    opts = ee.options(rolling=True, twisting=True, gravity_m_per_s2=(0.0, 0.0, -G_M_PER_S2), threads=int(threads),
                      skin_fraction=PREPARATION_SKIN_FRACTION)
    sim = ee.simulation(x, r, np.diag([width_m, width_m, top0 + d]), material=material(E_pour, prep_mu), options=opts,
                        walls=walls, periodic=(True, True, False), steps_per_cycle_N=STEPS_PER_CYCLE_N)
    rec = dict(n_particles=n, width_m=width_m, seed=seed, young_Pa=young_Pa, wall_young_Pa=Ew, loose_top_m=top0,
               dt_s=float(sim.dt_s))
    if inlet_drop_m is not None:
        v0 = math.sqrt(2.0 * G_M_PER_S2 * check_inlet_drop(inlet_drop_m))
        sim.velocities_m_per_s = np.tile((0.0, 0.0, -v0), (len(r), 1))
        rec.update(inlet_drop_m=float(inlet_drop_m), landing_speed_m_per_s=v0)
    t0 = math.sqrt(d / G_M_PER_S2)
    fall = math.sqrt(2 * top0 / G_M_PER_S2)
    rec["pour"] = _run_until_rest(sim, 2 * t0, max_s=fall + 400 * t0, min_s=fall)
    heap = float((np.asarray(sim.positions_m)[:, 2] + r).max())
    log(f"[campaign-2 specimen] poured: {rec['pour']['t_s']:.3f} s, heap top {heap * 1e3:.2f} mm "
        f"({time.perf_counter() - t_start:.0f} s)", quiet)
    if E_pour != young_Pa:      # stiffen at rest under gravity; the step follows Eq. 3.23 (dt ~ E^-1/2)
        sim.material = material(young_Pa, prep_mu)
        sim.dt_s = float(sim.dt_s) * math.sqrt(E_pour / young_Pa)
        for k in (BOTTOM, TOP):
            sim.set_wall_law(k, young_Pa * C.wall_young_Pa / C.young_Pa, 0.0, 0.0, False, False)
        rec.update(pour_young_Pa=E_pour, wall_young_Pa=young_Pa * C.wall_young_Pa / C.young_Pa,
                   dt_pour_s=rec["dt_s"], dt_s=float(sim.dt_s))
    # bring the top wall down to half a diameter above the heap (no contact on the way)
    v = 1.0
    gap = float(sim.wall_positions_m()[TOP]) - heap - 0.5 * d
    sim.set_wall_velocity(TOP, (0.0, 0.0, -v))
    sim.run(max(0, int(gap / v / float(sim.dt_s))))
    sim.hold_wall(TOP)
    target, rec["k0_passes"] = _k0_passes(sim, P0_PA * 3.0 / (1.0 + 2.0 * 0.5), t_start, quiet)
    rec["prep_mu"] = C.mu if prep_mu is None else float(prep_mu)
    if prep_mu is not None:
        sim.material = material(young_Pa)
    sim.set_gravity((0.0, 0.0, 0.0))
    ok, steps = _servo(sim, target, max_s=0.2)
    rec["gravity_off"] = dict(converged=ok, steps=int(steps))
    sim.set_velocity_gradient(np.zeros((3, 3)))
    rec.update(summary(sim))
    rec["wall_time_s"] = time.perf_counter() - t_start
    return sim, rec


def check_inlet_drop(h_m):
    """The inlet's height above the bed, in INLET_DROP_RANGE_M (one line naming the range)."""
    lo, hi = INLET_DROP_RANGE_M
    if not (isinstance(h_m, (int, float)) and math.isfinite(h_m) and lo <= h_m <= hi):
        raise ValueError(f"inlet_drop_m = {h_m!r}: the inlet's height above the bed must be in [{lo:g}, {hi:g}] m")
    return float(h_m)


def _k0_passes(sim, target, t_start, quiet):
    """Top-wall servo passes on sigma'_v, the target corrected until p' of the cube is 100 kPa
    within 1 %: (the last target, the record of each pass). A pass that has not converged is
    continued at the same target: correcting from a lagging p' overshot (version 1 loaded one
    specimen to p' = 140 kPa and unloaded it to 100, an OCR of 1.4 that raised its K0 from 0.38
    to 0.47)."""
    passes = []
    for _ in range(K0_MAX_PASSES):
        ok, steps = _servo(sim, target, max_s=0.2)
        s = cube_stress(sim)
        p = float(np.trace(s) / 3)
        passes.append(dict(target_Pa=target, converged=ok, steps=int(steps), p_cube_Pa=p, K0_cube=float(
            (s[0, 0] + s[1, 1]) / (2 * s[2, 2]))))
        log(f"[campaign-2 specimen] K0 pass {len(passes)}: sigma'_v target {target / 1e3:.2f} kPa, p'_cube "
            f"{p / 1e3:.2f} kPa, K0 {passes[-1]['K0_cube']:.3f} ({time.perf_counter() - t_start:.0f} s)", quiet)
        if abs(p / P0_PA - 1.0) < P_TOLERANCE and ok:
            break
        if ok:
            target *= P0_PA / p
    return target, passes


def summary(sim):
    """sigma'_v0, K0, p', e (global and cube), Z and Zm of a walled specimen."""
    s = cube_stress(sim)
    ws = sim.wall_stresses()
    e_g, e_c, n_c = void_ratios(sim)
    cs = sim.contact_stats()
    zb, zt = sorted(sim.wall_positions_m()[:2])
    return dict(sigma_v_cube_Pa=float(s[2, 2]), sigma_h_cube_Pa=float(0.5 * (s[0, 0] + s[1, 1])),
                p_cube_Pa=float(np.trace(s) / 3), K0_cube=float((s[0, 0] + s[1, 1]) / (2 * s[2, 2])),
                sigma_v_top_wall_Pa=float(ws[TOP]["normal_stress_Pa"]), sigma_v_bottom_wall_Pa=float(ws[BOTTOM]["normal_stress_Pa"]),
                e_global=float(e_g), e_cube=float(e_c), n_cube=n_c, height_m=float(zt - zb),
                Z=float(cs["Z"]), Zm=float(cs["Zm"]), n0=int(cs["n0"]), n1=int(cs["n1"]),
                mean_overlap_ratio=float(cs["mean_overlap_ratio"]))


def specimen_file(cache, n, width_m, young_Pa, seed, prep_mu=None, poly=False, pour_young_Pa=None, inlet_drop_m=None):
    mu = "" if prep_mu is None else f"_prepmu{prep_mu:g}"
    mu += "" if pour_young_Pa is None else f"_pourE{pour_young_Pa:.3g}"
    mu += "" if inlet_drop_m is None else f"_drop{inlet_drop_m * 1e3:g}mm"
    return Path(cache) / (f"c2walls{'_poly' if poly else ''}_n{int(n)}_w{width_m * 1e3:.4g}mm_E{young_Pa:.3g}{mu}"
                          f"_s{int(seed)}.npz")


def poly_diameters(n, seed):
    """(diameters, grading record) of the polydisperse specimen (campaign 3): Toyoura x10 cut at
    1.06 mm and rescaled to D50 by mass = 1.8 mm (studies.physics.grading.toyoura_campaign3), n drawn by
    number, stratified, from a stream of the seed of its own."""
    from studies.physics import grading as G
    table, ginfo = G.toyoura_campaign3(target_mean_m=C.diameter_m)
    d = G.sample_diameters(table, int(n), np.random.default_rng([int(seed), 3]), method="stratified")
    # the grading record names the function as first recorded in specimen provenance (kept)
    return d, dict(grading="Toyoura x10, cut at 1.06 mm, D50 by mass 1.8 mm (studies.grading.toyoura_campaign3)",
                   final_cut_m=float(ginfo["final_cut_m"]), d_min_m=float(d.min()), d_max_m=float(d.max()),
                   d50_mass_m=float(G.mean_sizes(table)["d50_mass"]))


def check(path, spec):
    """Refuses a specimen file that is not a walled campaign-2 specimen (one line, naming it)."""
    prm = (spec.provenance or {}).get("parameters") or {}
    if prm.get("campaign") != 2:
        raise ValueError(f"specimen: {path} is a campaign-{prm.get('campaign', '?')} specimen; campaign 2 needs "
                         "one made by studies.campaign2.specimen")
    if len(spec.walls) != 2 or tuple(spec.periodic) != (True, True, False):
        raise ValueError(f"specimen: {path} has {len(spec.walls)} walls and periodicity {tuple(spec.periodic)}; "
                         "campaign 2 needs walls top and bottom with x-y periodicity")


def _usable(p):
    spec, state, why = first_use.usable(p, "procedure_version", PROCEDURE_VERSION)
    if spec is None and why.startswith("made by another"):
        # version 1 differs from 2 only after an unconverged K0 pass: a file without one is the same
        old = first_use.usable(p, "procedure_version", 1, check=_every_k0_pass_converged)
        if old[0] is not None or old[2] == V1_OVERSHOT:
            return old
    return spec, state, why


def _every_k0_pass_converged(spec):
    passes = ((spec.provenance or {}).get("parameters") or {}).get("k0_passes") or []
    return None if passes and all(q["converged"] for q in passes) else V1_OVERSHOT


V1_OVERSHOT = "made by procedure version 1 with an unconverged K0 pass (its target overshot)"


def walled_specimen(n, width_m, young_Pa, seed, prep_mu=None, cache=DEFAULT_CACHE, threads=1, quiet=False,
                    poly=False, pour_young_Pa=None, inlet_drop_m=None):
    """(path, Specimen, exact engine state), made on first use; poly: the polydisperse grading of
    campaign 3 (poly_diameters); pour_young_Pa, inlet_drop_m: see make."""
    if inlet_drop_m is not None:
        check_inlet_drop(inlet_drop_m)

    def build(p, why):
        log(f"[campaign-2 specimen] {p}: {why}; making it ({n} {'polydisperse ' if poly else ''}particles, section "
            f"{width_m * 1e3:.4g} mm, E = {young_Pa:.3g} Pa)", quiet)
        diam, grec = poly_diameters(n, seed) if poly else (None, {})
        sim, rec = make(n, width_m, seed, young_Pa, prep_mu=prep_mu, threads=threads, quiet=quiet, diameters_m=diam,
                        pour_young_Pa=pour_young_Pa, inlet_drop_m=inlet_drop_m)
        rec.update(grec, poly=bool(poly))
        rec.update(campaign=2, procedure_version=PROCEDURE_VERSION, engine_build=S.engine_fingerprint(),
                   boundary="walls")
        S.save_simulation(sim, p, C, procedure=PROCEDURE, parameters=rec, seed=int(seed))
        log(f"[campaign-2 specimen] saved {p}: sigma'_v0 {rec['sigma_v_cube_Pa'] / 1e3:.2f} kPa, K0 "
            f"{rec['K0_cube']:.3f}, e {rec['e_global']:.4f} (cube {rec['e_cube']:.4f}), Z {rec['Z']:.2f} "
            f"({rec['wall_time_s']:.0f} s)", quiet)

    return first_use.made_once(specimen_file(cache, n, width_m, young_Pa, seed, prep_mu, poly, pour_young_Pa, inlet_drop_m),
                               _usable, build, "campaign2_specimen")


def check_young(path, spec, young_Pa):
    """Refuses a specimen file made at another E than the run's (one line naming both): a run at
    the thesis's 1e9 Pa must not start from a 1e8 specimen unless it is named as that variant
    (--young 1e8, which labels the run and its outputs)."""
    # the engine's own record is the E the file was made at (the campaign record is its nominal E)
    e_file = ((spec.material.get("engine") or {}).get("material") or {}).get("young_Pa") or \
        specimen_format.canonical_material(spec.material).get("young_Pa")
    if young_Pa is not None and e_file is not None and abs(float(e_file) / float(young_Pa) - 1) > 1e-9:
        raise ValueError(f"specimen: {path} was made at E = {float(e_file):.3g} Pa, and this run is at E = "
                         f"{float(young_Pa):.3g} Pa; allowed: a specimen made at the run's E, or the run named as "
                         f"the E = {float(e_file):.3g} Pa variant (--young {float(e_file):.3g})")


def load_specimen_file(path, young_Pa=None):
    """(Specimen, exact state) of a --specimen FILE, checked to be a walled campaign-2 one made at
    the run's E (check_young)."""
    spec = specimen_format.load_specimen(str(path))
    check(path, spec)
    check_young(path, spec, young_Pa)
    return spec, S.exact_state(Path(path), spec)


# The name as first recorded in specimen provenance: kept (make_specimen is in studies.specimen.prepare now).
PERIODIC_PROCEDURE = ("studies.prepare.make_specimen (periodic cell: isotropic to 50 kPa, then K0 on p' to 100 kPa, "
                      "with the study friction throughout)")


def periodic_specimen(n, young_Pa, seed, prep_mu=None, cache=DEFAULT_CACHE, threads=1, quiet=False):
    """(path, Specimen, exact state) of the fully periodic variant's specimen, made on first use:
    the same particles K0-consolidated to p' = 100 kPa in a periodic cell (no walls, no gravity).
    Its void ratio is what that preparation gives; it is reported beside the walled one's."""
    mu_c = C.mu if prep_mu is None else float(prep_mu)
    p = Path(cache) / (f"c2periodic_n{int(n)}_E{young_Pa:.3g}" + ("" if prep_mu is None else f"_prepmu{prep_mu:g}")
                       + f"_s{int(seed)}.npz")

    def build(p, why):
        from studies.specimen import prepare
        log(f"[campaign-2 periodic specimen] {p}: {why}; making it ({n} particles)", quiet)
        t0 = time.perf_counter()
        sim, rec = prepare.make_specimen(n=int(n), diameter_m=C.diameter_m, young_Pa=young_Pa,
                                         density_kg_m3=C.density_kg_m3, mu=C.mu, mu_rolling=C.mu_rolling,
                                         restitution=C.restitution, mu_compaction=mu_c, target_Pa=P0_PA,
                                         k0_on_mean_stress=True, seed=int(seed), threads=int(threads), quiet=quiet)
        rec = {k: v for k, v in rec.items() if k != "timestep"}
        s = np.asarray(sim.stress_Pa())
        cs = sim.contact_stats()
        rec.update(K0=float((s[0, 0] + s[1, 1]) / (2 * s[2, 2])), p_Pa=float(np.trace(s) / 3),
                   sigma_v_Pa=float(s[2, 2]), Z=float(cs["Z"]), Zm=float(cs["Zm"]), campaign=2, boundary="periodic",
                   procedure_version=PROCEDURE_VERSION, engine_build=S.engine_fingerprint(),
                   wall_time_s=time.perf_counter() - t0)
        S.save_simulation(sim, p, C, procedure=PERIODIC_PROCEDURE, parameters=rec, seed=int(seed))
        log(f"[campaign-2 periodic specimen] saved {p}: e {rec['e']:.4f}, K0 {rec['K0']:.3f} "
            f"({rec['wall_time_s']:.0f} s)", quiet)

    return first_use.made_once(p, _usable, build, "campaign2_specimen")


def load_periodic_file(path, young_Pa=None):
    spec = specimen_format.load_specimen(str(path))
    prm = (spec.provenance or {}).get("parameters") or {}
    if prm.get("campaign") != 2 or spec.walls or tuple(spec.periodic) != (True, True, True):
        raise ValueError(f"specimen: {path} is not a periodic campaign-2 specimen (campaign "
                         f"{prm.get('campaign', '?')}, {len(spec.walls)} walls)")
    check_young(path, spec, young_Pa)
    return spec, S.exact_state(Path(path), spec)
