"""Campaign 2's measures (compression-positive stresses; gamma positive when the bottom moves +x
relative to the top):

- whole specimen (as the thesis takes it): Z, Zm, N0, N1, overlaps;
- measurement cube (particles whose centres lie in the 20 mm cube; contacts weighted by how many
  of their two particles are in it): tau = sigma_zx, p', sigma'_v, sigma'_h, f_s, f_r, the fabric
  Phi_ij = <n_i n_j> and Phi_d (Eq. 2.10), the angles between the major directions of the
  strain increment, the stress and the fabric, the roses and D_c (Eq. 2.18);
- layers: 20 slabs between the walls (or of the periodic cell's height): mean velocity and
  accumulated displacement along x, and the exact solid fraction of each slab;
- the shear band, from the velocity-gradient profile of the layers.
"""
from __future__ import annotations

import math

import numpy as np

from studies.core.runner import Column, column_index
from studies.physics.fabric import axis_angle_deg, deviator_fabric, major_direction, principal_values_desc, rose

COLUMNS = [Column(*c) for c in (
    ("t_s", "s", "time since the start of shear"),
    ("cycle", "-", "t f (cyclic); 0 for monotonic"),
    ("step", "-", "engine steps since the start of shear"),
    ("gamma", "-", "shear strain: bottom-wall displacement along x / height (periodic: -F[0,2] of the cell)"),
    ("gamma_rate_per_s", "1/s", "d gamma / dt now"),
    ("tau_kPa", "kPa", "tau = sigma_zx of the cube (Love-Weber, compression-positive; > 0 resists gamma > 0)"),
    ("p_kPa", "kPa", "p' = tr(sigma)/3 of the cube"),
    ("sv_kPa", "kPa", "sigma'_v = sigma_zz of the cube"),
    ("sh_kPa", "kPa", "sigma'_h = (sigma_xx + sigma_yy)/2 of the cube"),
    ("q_kPa", "kPa", "sigma_1 - sigma_3 of the cube"),
    ("tau_wall_kPa", "kPa", "top wall's x force / area (walls; periodic: tau of the whole cell)"),
    ("sv_wall_kPa", "kPa", "top wall's normal force / area (walls; periodic: sigma_zz of the whole cell)"),
    ("Z", "-", "coordination number 2 Nc / Np, particle pairs, whole specimen (Eq. 2.6)"),
    ("Zm", "-", "mechanical coordination number, whole specimen (Eq. 4.22)"),
    ("N0_frac", "-", "share of particles without contact, whole specimen"),
    ("N1_frac", "-", "share of particles with one contact, whole specimen"),
    ("f_s", "-", "share of sliding contacts, cube"),
    ("f_r", "-", "share of contacts at the rolling limit, cube"),
    ("Phi_d", "-", "deviator fabric (Eq. 2.10), cube"),
    ("Phi1", "-", "major principal fabric value, cube"),
    ("Phi3", "-", "minor principal fabric value, cube"),
    ("angle_de1_phi1_deg", "deg", "angle between the major (compressive) strain-increment direction of the "
                                  "cube (since the last output) and the major fabric direction"),
    ("angle_s1_phi1_deg", "deg", "angle between the major principal stress direction and the major fabric "
                                 "direction, cube"),
    ("angle_s1_x_deg", "deg", "angle of the major principal stress direction in the zx plane, from +z towards +x"),
    ("I", "-", "inertial number |gamma_rate| d sqrt(rho / p'_cube) (Eq. 3.32)"),
    ("mean_overlap", "-", "mean s_n / d over force-carrying pair contacts, whole specimen"),
    ("max_overlap", "-", "max s_n / d"),
    ("n_contacts", "-", "force-carrying pair contacts, whole specimen"),
    ("n_cube", "-", "particles in the cube"),
    ("volume_rel_change", "-", "V / V0 - 1 (walls: section x wall gap; periodic: det H)"),
    ("kinetic_J", "J", "kinetic energy"),
    ("elastic_J", "J", "stored elastic energy (normal, tangential, rolling springs)"),
    ("dissipated_J", "J", "dissipated since the start of shear (dashpots, sliding, rolling, numerical)"),
    ("boundary_work_J", "J", "work done on the particles by the walls (periodic: by the cell) since the start"),
    ("energy_error_rel", "-", "(kinetic + elastic + dissipated - boundary work - its value at the start) / "
                              "max(boundary work, elastic at the start)"),
)]
COLUMN_NAMES = [c.name for c in COLUMNS]
COL = column_index(COLUMNS)


def slab_volume(z, r, a, b):
    """Volume of each sphere (centre height z, radius r) between the planes z = a and z = b."""
    lo = np.clip(a - z, -r, r)
    hi = np.clip(b - z, -r, r)
    F = lambda u: math.pi * (r * r * u - u ** 3 / 3.0)      # integral of the disc area pi (r^2 - u^2)
    return F(hi) - F(lo)


def unwrap_step(x_now, x_prev, H, periodic):
    """Displacement since x_prev, with the nearest periodic image along the periodic axes of H."""
    dx = np.asarray(x_now) - np.asarray(x_prev)
    Hinv = np.linalg.inv(H)
    s = dx @ Hinv.T
    for a in range(3):
        if periodic[a]:
            s[:, a] -= np.round(s[:, a])
    return s @ np.asarray(H).T


def layer_profiles(x, r, v_x, u_x, z_lo, z_hi, area_m2, n_layers):
    """Per layer (by centre height): mean v_x, mean accumulated u_x, and the exact solid fraction."""
    edges = np.linspace(z_lo, z_hi, n_layers + 1)
    idx = np.clip(((x[:, 2] - z_lo) / (z_hi - z_lo) * n_layers).astype(int), 0, n_layers - 1)
    cnt = np.bincount(idx, minlength=n_layers).astype(float)
    v = np.bincount(idx, weights=v_x, minlength=n_layers) / np.maximum(cnt, 1)
    u = np.bincount(idx, weights=u_x, minlength=n_layers) / np.maximum(cnt, 1)
    phi = np.array([slab_volume(x[:, 2], r, edges[k], edges[k + 1]).sum() for k in range(n_layers)])
    phi /= area_m2 * (edges[1] - edges[0])
    return v, u, phi


def shear_band(du_layers, z_centres, height_m, d_m, factor=2.0):
    """The band of a displacement-increment profile (layer means over some strain window): the
    velocity gradient between adjacent layers, normalised by its mean. A band is where it exceeds
    `factor` times the mean: its location is the gradient-weighted centre of the contiguous
    interfaces above half the peak around the peak, its width their extent. (z/H, width/d), or
    (None, None) when the profile is Couette-like (no interface above the factor) or still."""
    du = np.asarray(du_layers, dtype=float)
    g = np.abs(np.diff(du))
    if not np.isfinite(g).all() or g.sum() <= 0:
        return None, None
    g = g / g.mean()
    k = int(np.argmax(g))
    if g[k] < factor:
        return None, None
    a = b = k
    while a > 0 and g[a - 1] > 0.5 * g[k]:
        a -= 1
    while b < len(g) - 1 and g[b + 1] > 0.5 * g[k]:
        b += 1
    zi = 0.5 * (np.asarray(z_centres)[:-1] + np.asarray(z_centres)[1:])
    w = g[a:b + 1]
    z_band = float((zi[a:b + 1] * w).sum() / w.sum())
    dz = float(z_centres[1] - z_centres[0])
    return (z_band - float(z_centres[0] - 0.5 * dz)) / height_m, (b - a + 1) * dz / d_m


def strain_increment(x_prev, du, mask):
    """Best-fit (least squares) displacement gradient G of the cube's particles (du = G x + c),
    and the compression-positive strain increment -(G + G^T)/2."""
    X = np.asarray(x_prev)[mask]
    U = np.asarray(du)[mask]
    if len(X) < 4:
        return np.zeros((3, 3))
    A = np.hstack([X - X.mean(axis=0), np.ones((len(X), 1))])
    G = np.linalg.lstsq(A, U - U.mean(axis=0), rcond=None)[0][:3].T
    return -0.5 * (G + G.T)


def cube_contacts(sim, in_cube):
    """The pair contacts with their cube weight (0, 0.5 or 1: how many of the two particles lie in it)."""
    c = sim.contacts()
    i, j = np.asarray(c["i"]), np.asarray(c["j"])
    w = 0.5 * (in_cube[i].astype(float) + in_cube[j].astype(float))
    return c, w


def cube_fabric(c, w):
    n = np.asarray(c["normal"]).reshape(-1, 3)
    sw = w.sum()
    if sw <= 0:
        return np.zeros((3, 3)), 0.0, 0.0
    F = (n * w[:, None]).T @ n / sw
    fs = float((np.asarray(c["sliding"], dtype=float) * w).sum() / sw)
    fr = float((np.asarray(c["at_rolling_limit"], dtype=float) * w).sum() / sw)
    return F, fs, fr


def cube_rose(c, w):
    keep = w > 0
    return rose(np.asarray(c["normal"]).reshape(-1, 3)[keep], np.asarray(c["normal_force_N"])[keep], w[keep])


def fabric_row(F, s, de):
    """(Phi_d, Phi1, Phi3, angle(de1, Phi1), angle(s1, Phi1), angle of s1 in the zx plane from +z)."""
    phi = principal_values_desc(F)
    f1 = major_direction(F)
    s1 = major_direction(s)
    a_de = axis_angle_deg(major_direction(de), f1) if np.abs(de).max() > 0 else float("nan")
    ang_zx = math.degrees(math.atan2(s1[0], s1[2])) % 180.0
    return deviator_fabric(phi), phi[0], phi[2], a_de, axis_angle_deg(s1, f1), ang_zx


def centroid_distance(sim, in_cube, r50_m):
    """D_c = mean |P - O| / R_50 over the cube's particles (Eq. 2.18; Voro++ radical cells)."""
    dc = np.asarray(sim.centroid_distances_m())
    return float(dc[in_cube].mean() / r50_m) if in_cube.any() else float("nan")


def volume_fraction_map(x, r, z_lo, z_hi, width_x_m, area_m2, d_m, nz=20):
    """Solid fraction in bins of the zx plane (averaged over y). Along z there are nz slabs with
    exact sphere-slab volumes. Along x the bins are at least 2 d wide, and each sphere is spread
    over them by its exact slab fractions, periodic images included. The product of the two
    fractions stands for the sphere-box volume: it conserves each sphere's volume, and it smooths
    within a particle's size."""
    nx = max(1, int(width_x_m // (2.0 * d_m)))
    ez = np.linspace(z_lo, z_hi, nz + 1)
    ex = np.linspace(0.0, width_x_m, nx + 1)
    xm = np.mod(x[:, 0], width_x_m)
    vol = 4.0 / 3.0 * math.pi * r ** 3
    Vz = np.stack([slab_volume(x[:, 2], r, ez[k], ez[k + 1]) for k in range(nz)], axis=1)      # N x nz
    Fx = np.stack([sum(slab_volume(xm + s, r, ex[k], ex[k + 1]) for s in (-width_x_m, 0.0, width_x_m))
                   for k in range(nx)], axis=1) / vol[:, None]                                  # N x nx
    return (Vz.T @ Fx) / ((area_m2 / nx) * (ez[1] - ez[0]))
