"""The state of a walled specimen by region: the whole box, the thesis's central measurement
cube (the middle 9 mm of 10, fractional 0.05-0.95) and the wall layers (the rest), each with
e, K0, p', Z, Z_m, the rattler share and the deviator fabric Phi_d; and e against the distance
to the nearest wall. Compression-positive. Regions are by particle centres in the box's own
fractional coordinates for the contact measures (Z, Z_m, rattlers, Phi_d); a region's e is by
volume (Monte-Carlo solid fraction), the whole box's exact (the thesis's particle count)."""
from __future__ import annotations

import numpy as np

from studies.physics.fabric import deviator_fabric, principal_values_desc

CUBE = ((0.05, 0.05, 0.05), (0.95, 0.95, 0.95))


def _fractional(sim):
    H = np.asarray(sim.cell_H_m)
    s = np.linalg.solve(H, np.asarray(sim.positions_m).T).T
    per = np.asarray(sim.periodic, bool)
    return np.where(per, s - np.floor(s), s)


def _network(sim, mask):
    """Z, Z_m, rattler share and Phi_d of the particles in mask (pair contacts that carry force;
    wall contacts count towards a particle's contacts, as a wall is a neighbour that holds it)."""
    c = sim.contacts()
    i, j = np.asarray(c["i"]), np.asarray(c["j"])
    fn = np.asarray(c["normal_force_N"])
    live = fn > 0
    i, j, nrm = i[live], j[live], np.asarray(c["normal"])[live]
    n = int(sim.n_particles)
    count = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    w = sim.wall_contacts()
    wp = np.asarray(w["particle"])[np.asarray(w["normal_force_N"]) > 0]
    count_w = count + np.bincount(wp, minlength=n)
    k = count[mask]
    N = len(k)
    if N == 0:
        return dict(Z=None, Zm=None, rattlers=None, Phi_d=None, Z_with_walls=None)
    kw = count_w[mask]
    held = k >= 2
    pick = mask[i] | mask[j]
    fab = np.einsum("ki,kj->ij", nrm[pick], nrm[pick]) / max(1, int(pick.sum()))
    return dict(Z=float(k.mean()), Zm=float(k[held].mean()) if held.any() else 0.0,
                rattlers=float(np.mean(k < 2)), Phi_d=float(deviator_fabric(principal_values_desc(fab))),
                Z_with_walls=float(kw.mean()))


def _solid_fraction(sim, lo, hi, n_points=400_000, seed=0, outside=False):
    """The solid fraction of a region of fractional cell coordinates (or of the box outside it),
    by seeded Monte-Carlo points: a point is solid when it lies inside its nearest sphere. By
    volume, not by centres: a region whose faces cut through particle layers is not biased by
    where the centres of a layer fall."""
    from scipy.spatial import cKDTree
    H = np.asarray(sim.cell_H_m)
    x, r = np.asarray(sim.positions_m, float), np.asarray(sim.radii_m, float)
    u = np.random.default_rng(seed).uniform(0.0, 1.0, (int(n_points), 3))
    inside = np.all((u >= lo) & (u < hi), axis=1)
    u = u[~inside] if outside else u[inside]
    P = u @ H.T
    dist, idx = cKDTree(x).query(P)
    return float(np.mean(dist < r[idx]))


def _e_of(phi):
    return float(1.0 / phi - 1.0) if phi > 0 else None


def _stress_record(s):
    s = 0.5 * (np.asarray(s) + np.asarray(s).T)
    return dict(p_kPa=float(np.trace(s) / 3e3), K0=float((s[0, 0] + s[1, 1]) / (2 * s[2, 2])) if s[2, 2] else None,
                sigma_kPa=(s / 1e3).tolist())


def regions(sim, cube=CUBE):
    """{'box', 'cube', 'wall_layers'}: e, p', K0, Z, Z_m, rattlers, Phi_d, n."""
    s = _fractional(sim)
    lo, hi = cube
    in_cube = np.all((s >= lo) & (s < hi), axis=1)
    V = abs(float(np.linalg.det(np.asarray(sim.cell_H_m))))
    everyone = np.ones(len(s), bool)
    rc = sim.region_stress(*cube)
    phi_cube = _solid_fraction(sim, lo, hi)
    phi_layers = _solid_fraction(sim, lo, hi, outside=True)
    r = np.asarray(sim.radii_m)
    e_box = float(V / np.sum(4.0 / 3.0 * np.pi * r ** 3) - 1.0)      # exact: the count and the box
    out = {"box": dict(n=int(len(s)), e=e_box, **_stress_record(sim.stress_Pa()), **_network(sim, everyone)),
           "cube": dict(n=int(in_cube.sum()), e=_e_of(phi_cube), **_stress_record(rc["stress_Pa"]),
                        **_network(sim, in_cube)),
           "wall_layers": dict(n=int((~in_cube).sum()), e=_e_of(phi_layers), **_network(sim, ~in_cube))}
    out["e_definition"] = ("box: exact, box volume over the spheres' volume, minus 1; cube and wall layers: by "
                           "volume, 1/phi - 1 with phi from 400,000 seeded Monte-Carlo points")
    out["cube"]["fractional"] = [list(lo), list(hi)]
    return out


def e_profile(sim, n_points=1_000_000, seed=0, max_d=6.0):
    """e against the distance to the nearest wall (in mean diameters): e = 1/phi - 1 of each bin's
    Monte-Carlo solid fraction (studies.campaign1.box.wall_layer_profile, bins of 0.25 d). Walls
    are the box's faces (an axis-aligned box, as after preparation)."""
    from studies.campaign1.box import LAYER_BIN_D, wall_layer_profile
    L = np.diag(np.asarray(sim.cell_H_m))
    d = 2.0 * float(np.mean(sim.radii_m))
    max_d = min(max_d, LAYER_BIN_D * np.floor(L.min() / (2 * d) / LAYER_BIN_D))   # no bin past the centre (empty: NaN)
    prof = wall_layer_profile(sim.positions_m, sim.radii_m, L, n_points=n_points, seed=seed, max_d=max_d)
    edges, phi = prof["bin_edges_d"], np.asarray(prof["solid_fraction"])
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.where(phi > 0, 1.0 / phi - 1.0, np.nan)
    return dict(distance_d=(0.5 * (edges[1:] + edges[:-1])).tolist(), solid_fraction=phi.tolist(), e=e.tolist(),
                points=int(n_points), bin_d=LAYER_BIN_D, box_d=np.asarray(prof["box_d"]).tolist())
