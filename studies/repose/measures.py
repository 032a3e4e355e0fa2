"""The heap's surface and its angle, as the thesis measures it (section 4.3.1): the surface
height in 30 radial bins around the cylinder's axis, a least-squares slope with the extreme
bins removed, the angle with its fit error, and its spread over the azimuth.

Surface height of a bin: the highest particle top (z + r) whose centre lies in it, taken per
azimuthal sector (N_SECTORS of them) and averaged over the sectors that hold a particle, so
that one bin's value is not the maximum over the whole ring (that would pick the outliers of
a rough surface). The bins run from the axis to the heap's toe, the radius that holds
TOE_QUANTILE of the particles (a few far rollers do not stretch the bins).
"""
from __future__ import annotations

import math

import numpy as np

from studies.core import runner

C = runner.Column
COLUMNS = [
    C("t_s", "s", "simulated time"),
    C("phase", "-", "0 drop (reduced g, cylinder held), 1 settle (g), 2 lift, 3 rest (cylinder clear and held)"),
    C("kinetic_J", "J", "translational + rotational kinetic energy of the particles"),
    C("ke_ratio", "-", "kinetic energy / its peak in this phase (phase 3: peak since the lift began)"),
    C("cylinder_z_m", "m", "height of the cylinder's rim above the base plate"),
    C("heap_top_m", "m", "highest particle top (z + r) above the base plate"),
    C("toe_m", "m", "radius from the axis holding 99 % of the particle centres"),
    C("angle_deg", "deg", "angle of the heap's surface now (30 bins, 3 trimmed each end); NaN before the lift"),
    C("n_contacts", "-", "force-carrying contacts, pairs and walls"),
    C("Z", "-", "coordination number (pair contacts per particle, all particles)"),
    C("max_overlap_ratio", "-", "largest overlap / diameter of a contact"),
    C("base_force_N", "N", "normal force on the base plate (the fill's weight at rest)"),
    C("cylinder_force_N", "N", "normal force on the cylinder"),
]
COL = runner.column_index(COLUMNS)


def heap_profile(positions_m, radii_m, axis_m, n_bins=30, n_sectors=8, toe_quantile=0.99, base_z_m=0.0):
    """Dict: bin edges and centres (m from the axis), the surface height per sector and bin
    (m above the base; NaN where a cell is empty) and its sector mean per bin."""
    x = np.asarray(positions_m, dtype=float)
    r = np.asarray(radii_m, dtype=float)
    dx, dy = x[:, 0] - axis_m[0], x[:, 1] - axis_m[1]
    rho = np.hypot(dx, dy)
    top = x[:, 2] + r - base_z_m
    toe = float(np.quantile(rho, toe_quantile))
    edges = np.linspace(0.0, toe, n_bins + 1)
    b = np.minimum((rho / toe * n_bins).astype(int), n_bins)   # n_bins: beyond the toe
    s = np.minimum(((np.arctan2(dy, dx) + math.pi) / (2 * math.pi) * n_sectors).astype(int), n_sectors - 1)
    h = np.full((n_sectors, n_bins + 1), -np.inf)
    np.maximum.at(h, (s, b), top)
    h = h[:, :n_bins]
    h[~np.isfinite(h)] = np.nan
    filled = np.isfinite(h).sum(axis=0)
    mean = np.where(filled > 0, np.nansum(h, axis=0) / np.maximum(filled, 1), np.nan)
    return dict(edges_m=edges, centres_m=0.5 * (edges[1:] + edges[:-1]), height_by_sector_m=h,
                height_m=mean, toe_m=toe)


def fit_slope(x, y):
    """Least squares y = a + b x over the finite points: (b, standard error of b, a, points)."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = np.asarray(x)[ok], np.asarray(y)[ok]
    if len(x) < 3:
        return math.nan, math.nan, math.nan, int(len(x))
    xm = x.mean()
    sxx = float(((x - xm) ** 2).sum())
    b = float(((x - xm) * (y - y.mean())).sum() / sxx)
    a = float(y.mean() - b * xm)
    res = y - a - b * x
    se = math.sqrt(float((res ** 2).sum()) / (len(x) - 2) / sxx)
    return b, se, a, int(len(x))


def angle_of_repose(profile, trim_bins=3):
    """The angle (deg) of the sector-mean profile over bins trim_bins .. n - trim_bins - 1, its
    fit error (deg, from the slope's standard error), the per-sector angles and their spread
    (sample standard deviation, deg)."""
    n = len(profile["centres_m"])
    sl = slice(trim_bins, n - trim_bins)
    xc = profile["centres_m"][sl]
    b, se, a, npts = fit_slope(xc, profile["height_m"][sl])
    ang = math.degrees(math.atan(-b)) if math.isfinite(b) else math.nan
    err = math.degrees(se / (1.0 + b * b)) if math.isfinite(se) else math.nan   # d(atan)/db = 1/(1+b^2)
    sectors = []
    for hs in profile["height_by_sector_m"]:
        bs = fit_slope(xc, hs[sl])[0]
        sectors.append(math.degrees(math.atan(-bs)) if math.isfinite(bs) else math.nan)
    sec = np.array(sectors)
    fin = sec[np.isfinite(sec)]
    spread = float(np.std(fin, ddof=1)) if len(fin) > 1 else math.nan
    return dict(angle_deg=ang, angle_fit_error_deg=err, angle_azimuthal_spread_deg=spread,
                sector_angles_deg=sectors, intercept_m=a, slope=b, fit_points=npts,
                fit_range_m=[float(xc[0]), float(xc[-1])] if len(xc) else [math.nan, math.nan])
