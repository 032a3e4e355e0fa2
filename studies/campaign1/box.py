"""Campaign 1 in the thesis's own boundary: a box of six frictionless walls that deforms with the
strain path (each wall a face of the deformed box; the particles are not carried by the affine
field, the walls push them).

- The box specimen: studies.specimen.prepare.make_specimen in a box of six cell-face walls (E_b =
  1e9 Pa, frictionless): a random cloud, isotropic compaction with mu = 0.1 to 50 kPa, then
  K0 (lateral faces fixed, the top face's servo on p') to 100 kPa with the study friction. Its
  void ratio is whatever that gives (the whole box, loose wall layers included); it is not
  searched for a target e (the periodic specimens are, studies.specimen). Cached as a
  dem-specimen file with its exact engine-state sidecar in <cache>/box/.
- The box measures, appended to the periodic columns: the wall-force stress (the boundary
  stress of the walls, -(1/V) sum f (x) x_c), the Love-Weber stress of the inner cube (the
  particles whose centres lie in the central half of the box along each edge, in the box's
  own coordinates, so the cube deforms with it) and the box volume against det F.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from studies import specimen as S
from studies.campaign1.config import CAMPAIGN as C
from studies.campaign1.config import layer_share
from studies.campaign1.measures import INNER_CUBE
from studies.core.runner import Column, log
from studies.specimen import first_use
from studies.specimen import prepare

# The name as first recorded in specimen provenance (and summaries' preparation): kept, though the
# function now lives in studies.specimen.prepare.
BOX_PROCEDURE = "studies.campaign1.box (studies.prepare.make_specimen in a box of six cell-face walls)"
BOX_PROCEDURE_VERSION = 1
PREP = dict(mu_compaction=0.1, target_Pa=C.target_Pa, k0_on_mean_stress=True, local_damping=0.2,
            box_wall_young_Pa=C.wall_young_Pa)

_COMPONENTS = (("xx", 0, 0), ("yy", 1, 1), ("zz", 2, 2), ("xy", 0, 1), ("yz", 1, 2), ("zx", 2, 0))
COLUMNS = ([Column(f"s{c}_wall_kPa", "kPa", f"wall-force stress sigma_{c}: -(1/V) sum over wall contacts of "
                   "f (x) x_contact, symmetric, compression-positive") for c, _, _ in _COMPONENTS]
           + [Column("p_wall_kPa", "kPa", "mean wall-force stress")]
           + [Column(f"s{c}_cube_kPa", "kPa", f"Love-Weber sigma_{c} of the inner cube (particles with centres in "
                     "the central half of the box along each edge, over the cube's volume)") for c, _, _ in _COMPONENTS]
           + [Column("p_cube_kPa", "kPa", "mean Love-Weber stress of the inner cube"),
              Column("n_cube", "-", "particles in the inner cube"),
              Column("box_volume_rel", "-", "V / (det F V0) - 1: the box volume against the prescribed path")]
           # appended by issue 27 (the columns above keep their places)
           + [Column(f"s{c}_cube9_kPa", "kPa", f"Love-Weber sigma_{c} of the thesis's measurement cube (centres in "
                     "fractional 0.05-0.95 of each edge: the central 9 mm of a 10 mm box)") for c, _, _ in _COMPONENTS]
           + [Column("p_cube9_kPa", "kPa", "mean Love-Weber stress of the measurement cube"),
              Column("dissipated_J_m3", "J/m3", "contact dissipation since the start of the path (normal damping, "
                     "sliding, rolling; engine energy bookkeeping) over the initial box volume"),
              Column("boundary_work_J_m3", "J/m3", "work done on the particles by the walls since the start of the "
                     "path (engine bookkeeping) over the initial box volume")]
           + [Column(f"Fdel_{i}{j}", "-", f"delivered deformation gradient F[{i},{j}] of the measurement cube's "
                     "particles: the product of the best-fit affine increments between outputs "
                     "(studies.campaign1.delivered)") for i in range(3) for j in range(3)])


def box_specimen_file(cache, n, seed):
    return Path(cache.specimens) / "box" / f"c1box_n{int(n)}_s{int(seed)}.npz"


def _usable(p, n, seed):
    def same(spec):
        if len(spec.radii_m) != int(n) or (spec.provenance or {}).get("seed") != int(seed):
            return "another size or seed"
        return None
    return first_use.usable(p, "box_procedure_version", BOX_PROCEDURE_VERSION, same)


def box_specimen(n, seed, cache, threads=1, quiet=False):
    """(path, Specimen, exact engine state) of the campaign-1 box specimen of n particles, made on
    first use (see the module's text) and kept in <cache>/box/."""

    def make(p, why):
        log(f"[box specimen] {p}: {why}; making a {n}-particle campaign-1 specimen in a box of six walls", quiet)
        t0 = time.perf_counter()
        sim, rec = prepare.make_specimen(n=int(n), diameter_m=C.diameter_m, young_Pa=C.young_Pa,
                                         density_kg_m3=C.density_kg_m3, mu=C.mu, mu_rolling=C.mu_rolling,
                                         restitution=C.restitution, seed=int(seed), threads=int(threads),
                                         quiet=quiet, **PREP)
        rec = {k: v for k, v in rec.items() if k != "timestep"}
        s = np.asarray(sim.stress_Pa())
        rec.update(K0=float((s[0, 0] + s[1, 1]) / (2 * s[2, 2])), p_Pa=float(np.trace(s) / 3),
                   box_procedure_version=BOX_PROCEDURE_VERSION, engine_build=S.engine_fingerprint(), campaign=1,
                   wall_time_s=time.perf_counter() - t0)
        S.save_simulation(sim, p, C, procedure=BOX_PROCEDURE, parameters=rec, seed=int(seed))
        log(f"[box specimen] saved {p}: e = {rec['e']:.4f}, K0 = {rec['K0']:.3f}, p' = {rec['p_Pa'] / 1e3:.2f} kPa "
            f"({rec['wall_time_s']:.0f} s)", quiet)

    return first_use.made_once(box_specimen_file(cache, n, seed), lambda p: _usable(p, n, seed), make,
                            "campaign1_specimen")


CUBE9 = ((0.05, 0.05, 0.05), (0.95, 0.95, 0.95))
_DISSIPATION = ("dissipated_normal_J", "dissipated_sliding_J", "dissipated_rolling_J")


class DeliveredTracker:
    """The measurement cube's particles (fixed at the start of the path) and the product of
    the best-fit affine increments of their positions between outputs: the strain the walls
    deliver to the interior. Its state is JSON-able, so that a resumed run goes on with it."""

    def __init__(self, sim=None):
        self.F = np.eye(3)
        self.ids = self.x = None
        if sim is not None:
            x = np.asarray(sim.positions_m)
            s = np.linalg.solve(np.asarray(sim.cell_H_m), x.T).T
            lo, hi = CUBE9
            self.ids = np.nonzero(np.all((s >= lo) & (s < hi), axis=1))[0]
            self.x = x[self.ids].copy()

    def update(self, sim):
        from studies.campaign1.delivered import affine_fit
        x = np.asarray(sim.positions_m)[self.ids]
        self.F = (np.eye(3) + affine_fit(self.x, x)) @ self.F
        self.x = x.copy()
        return self.F

    def state(self):
        return dict(F=self.F.tolist(), ids=self.ids.tolist(), x=self.x.tolist())

    @classmethod
    def from_state(cls, d):
        t = cls()
        t.F, t.ids, t.x = np.asarray(d["F"], float), np.asarray(d["ids"], int), np.asarray(d["x"], float)
        return t


def measure_row(sim, V0_m3, tracker=None, energy0=None):
    """The box columns (COLUMNS) now. The strain paths are isochoric: det F = 1. tracker: a
    DeliveredTracker (advanced here); energy0: the engine energy dict at the path's start."""
    wall = np.asarray(sim.boundary_stress_Pa())
    cube = sim.region_stress(*INNER_CUBE)
    sc = np.asarray(cube["stress_Pa"])
    sc = 0.5 * (sc + sc.T)
    row = [wall[i, j] / 1e3 for _, i, j in _COMPONENTS] + [np.trace(wall) / 3e3]
    row += [sc[i, j] / 1e3 for _, i, j in _COMPONENTS] + [np.trace(sc) / 3e3, float(cube["n_particles"])]
    row.append(sim.volume_m3 / V0_m3 - 1.0)
    c9 = np.asarray(sim.region_stress(*CUBE9)["stress_Pa"])
    c9 = 0.5 * (c9 + c9.T)
    row += [c9[i, j] / 1e3 for _, i, j in _COMPONENTS] + [np.trace(c9) / 3e3]
    en = sim.energy()
    e0 = energy0 or {k: 0.0 for k in en}
    row += [sum(en[k] - e0[k] for k in _DISSIPATION) / V0_m3, (en["boundary_work_J"] - e0["boundary_work_J"]) / V0_m3]
    F = tracker.update(sim) if tracker is not None else np.full((3, 3), np.nan)
    row += [float(F[i, j]) for i in range(3) for j in range(3)]
    return row


MIN_WIDTH_D = 6.0      # a deformed box narrower than this (face to face) would push walls through centres


def check_amplitudes(H0_m, amp, frequency_hz, diameter_m, ramp_cycles=0.0):
    """Refuses (ValueError, one line) a path whose full amplitude would bring two opposite faces
    of the deformed box closer than MIN_WIDTH_D diameters: walls that close in further than
    that cross the centres of the particle layers between them."""
    from studies.campaign1.paths import deformation_formula
    H0 = np.asarray(H0_m, float)
    worst, where = np.inf, None
    for t in np.linspace(0.0, 1.0 / frequency_hz, 73):
        H = deformation_formula(amp, frequency_hz, 0.0, t) @ H0
        V = abs(np.linalg.det(H))
        for k in range(3):
            a, b = H[:, (k + 1) % 3], H[:, (k + 2) % 3]
            w = V / np.linalg.norm(np.cross(a, b)) / diameter_m
            if w < worst:
                worst, where = w, k
    if worst < MIN_WIDTH_D:
        big = max(amp, key=lambda c: amp[c])
        raise ValueError(f"amplitude {big} = {amp[big]:g}: the box would narrow to {worst:.2f} d across axis "
                         f"{'xyz'[where]} at full amplitude; allowed: amplitudes that keep every face-to-face width "
                         f">= {MIN_WIDTH_D:g} d (walls would cross particle centres)")
    return worst


LAYER_BIN_D = 0.25     # width of the wall-distance bins, in mean diameters


def wall_layer_profile(positions_m, radii_m, box_m, n_points=2_000_000, seed=0, max_d=5.0):
    """The solid fraction of a walled box against the distance to the nearest wall, measured by
    seeded Monte-Carlo points (a point is solid when it lies inside its nearest sphere). Returns
    dict(bin_edges_d, solid_fraction, points, distance_d, solid) with distances in mean
    diameters; box_m: the box's edge lengths (walls at 0 and L on each axis)."""
    from scipy.spatial import cKDTree
    x, r, L = np.asarray(positions_m, float), np.asarray(radii_m, float), np.asarray(box_m, float)
    d = 2.0 * float(np.mean(r))
    P = np.random.default_rng(seed).uniform(0.0, 1.0, (int(n_points), 3)) * L
    dist, idx = cKDTree(x).query(P)
    solid = dist < r[idx]
    dw = np.min(np.minimum(P, L - P), axis=1) / d
    edges = np.arange(0.0, max_d + 1e-9, LAYER_BIN_D)
    k = np.digitize(dw, edges) - 1
    ok = (k >= 0) & (k < len(edges) - 1)
    cnt = np.bincount(k[ok], minlength=len(edges) - 1)
    sol = np.bincount(k[ok], weights=solid[ok], minlength=len(edges) - 1)
    return dict(bin_edges_d=edges, solid_fraction=np.where(cnt > 0, sol / np.maximum(cnt, 1), np.nan),
                distance_d=dw, solid=solid, box_d=L / d)


def layer_split(profile, cut_d):
    """(interior, layer) mean solid fractions of a profile, split at cut_d from the walls."""
    dw, solid = profile["distance_d"], profile["solid"]
    return float(solid[dw >= cut_d].mean()), float(solid[dw < cut_d].mean())


def global_void_ratio_of_a_box(profile, side_d, cut_d):
    """(e_global, e_interior) of a cubic box side_d diameters wide whose layer within cut_d of
    the walls has this profile's mean solid fraction there, and whose interior has the
    profile's solid fraction beyond cut_d: the measured wall layer carried to another box size."""
    f_in, f_layer = layer_split(profile, cut_d)
    w = layer_share(cut_d, side_d)
    f = w * f_layer + (1.0 - w) * f_in
    return 1.0 / f - 1.0, 1.0 / f_in - 1.0
