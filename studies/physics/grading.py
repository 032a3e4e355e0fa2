"""Particle-size distributions: grading tables (percent passing by mass), the Toyoura
sand curve of campaign 3, mean-size definitions, and reproducible sampling of diameters.

Toyoura sand source
-------------------
studies/data/toyoura_grading.csv holds a Toyoura sand grading curve fitted to the index
values of Verdugo & Ishihara (1996), "The steady state of sandy soils", Soils and
Foundations 36(2):81-91 (D50 = 0.17 mm, Uc = 1.7, no fines), the sand also used in
Ishihara (1993), Geotechnique 43(3):351-415. The points are APPROXIMATE: a log-normal
by mass fitted to D50 and Uc, not a digitisation of the published figure (see the CSV
header).

Model of a table between its points
-----------------------------------
A table is (d_k, P_k): P_k = percent of the MASS finer than d_k, non-decreasing from 0
to 100. Between two points the mass is spread uniformly in ln d (equivalently P is
interpolated linearly in log d, the usual way of reading D_x off a grading curve).
Every function here (D_x, truncation, moments, sampling) uses that one model, so they are
mutually consistent.

Mass versus number
------------------
A sieve curve weights by mass. For spheres of one density, the number of particles per
unit mass of size d is proportional to 1/d^3. Inside bin k (mass fraction m_k, uniform in
u = ln d over [ln a, ln b]) the NUMBER density in u is proportional to
(m_k / ln(b/a)) * exp(-3u); the number weight of the bin is
w_k = m_k / ln(b/a) * (a^-3 - b^-3) / 3, and a diameter is drawn inside the bin by the
exact inverse CDF d = (a^-3 - xi (a^-3 - b^-3))^(-1/3). sample_diameters draws numbers this
way, so the mass-weighted curve of the sample reproduces the table.

"Mean size" definitions (MEAN_DEFINITIONS)
------------------------------------------
  d50_mass    D50 of the (truncated) mass-passing curve, log-linear interpolation.
  d50_number  median diameter by number.
  mean_number_D1_0  number-mean diameter D[1,0] = sum d / N.
  sauter_D3_2  Sauter mean D[3,2] = sum d^3 / sum d^2.
  mean_mass_D4_3    mass-weighted mean diameter D[4,3] = sum d^4 / sum d^3.
Campaign 3 (Toyoura x10, cut at 1.06 mm) asks for a mean size of 1.8 mm; toyoura_campaign3
reports all five and can rescale so the chosen one is exactly 1.8 mm (default: d50_mass).

API
---
GradingTable(diameters_m, passing_percent, source="")
load_grading_csv(path) / load_toyoura()                      -> GradingTable
passing_at(table, d_m) / diameter_at(table, percent)          D_x read off the curve
scaled(table, factor) / truncate_below(table, d_cut_m)        (renormalised to 100 %)
mean_sizes(table) -> dict                                     the definitions above, plus D10, D60, Uc
rescale_to_mean(table, target_m, definition) -> (table, factor)
toyoura_campaign3(scale=10, cut_m=1.06e-3, target_mean_m=None, definition="d50_mass") -> (table, info)
sample_diameters(table, n, seed, method="random"|"stratified") -> np.ndarray (m)
monodisperse(n, d_m) -> np.ndarray
mass_passing_of_sample(diameters_m, sizes_m) -> percent
"""
from __future__ import annotations

import csv
import dataclasses
import os
from typing import Dict, Optional, Sequence, Tuple, Union

import numpy as np

DATA_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")   # studies/data
TOYOURA_CSV = os.path.join(DATA_DIR, "toyoura_grading.csv")

MEAN_DEFINITIONS = {
    "d50_mass": "D50 of the mass-passing curve (log-linear interpolation)",
    "d50_number": "median diameter by number",
    "mean_number_D1_0": "number-mean diameter D[1,0] = sum(d)/N",
    "sauter_D3_2": "Sauter mean diameter D[3,2] = sum(d^3)/sum(d^2)",
    "mean_mass_D4_3": "mass-weighted mean diameter D[4,3] = sum(d^4)/sum(d^3)",
}

CAMPAIGN3_SCALE = 10.0
CAMPAIGN3_CUT_M = 1.06e-3
CAMPAIGN3_MEAN_M = 1.8e-3


@dataclasses.dataclass(frozen=True, eq=False)
class GradingTable:
    """Grading curve: diameters_m strictly increasing (> 0), passing_percent the percent of
    mass finer than each diameter, non-decreasing, first 0 and last 100."""
    diameters_m: np.ndarray
    passing_percent: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        d = np.array(self.diameters_m, dtype=float).reshape(-1)
        p = np.array(self.passing_percent, dtype=float).reshape(-1)
        if d.size != p.size:
            raise ValueError(f"diameters_m and passing_percent: lengths differ ({d.size} vs {p.size})")
        if d.size < 2:
            raise ValueError(f"diameters_m: a grading table needs at least 2 points, found {d.size}")
        if not (np.all(np.isfinite(d)) and np.all(d > 0)):
            raise ValueError("diameters_m: must be finite and > 0 (allowed range (0, inf) m)")
        if np.any(np.diff(d) <= 0):
            k = int(np.argmax(np.diff(d) <= 0))
            raise ValueError(f"diameters_m: must be strictly increasing; row {k + 1} ({d[k + 1]!r}) "
                             f"does not exceed row {k} ({d[k]!r})")
        if not np.all(np.isfinite(p)) or np.any(p < 0) or np.any(p > 100):
            raise ValueError("passing_percent: must be finite, in [0, 100]")
        if np.any(np.diff(p) < 0):
            k = int(np.argmax(np.diff(p) < 0))
            raise ValueError(f"passing_percent: must be non-decreasing; row {k + 1} ({p[k + 1]}) < row {k} ({p[k]})")
        if p[0] != 0.0 or p[-1] != 100.0:
            raise ValueError(f"passing_percent: must start at 0 and end at 100 (found {p[0]} ... {p[-1]}); "
                             "use truncate_below to cut a curve, or close it explicitly")
        d.setflags(write=False)
        p.setflags(write=False)
        object.__setattr__(self, "diameters_m", d)
        object.__setattr__(self, "passing_percent", p)

    @property
    def mass_fractions(self) -> np.ndarray:
        """Mass fraction of each bin [d_k, d_k+1] (sums to 1)."""
        return np.diff(self.passing_percent) / 100.0


# ------------------------------------------------------------------------------ tables

def load_grading_csv(path: str) -> GradingTable:
    """Read a CSV with header `diameter_mm,percent_passing_by_mass`; lines starting with '#'
    are comments and become the table's `source` text."""
    comments, rows = [], []
    with open(path, newline="") as fh:
        for line in fh:
            if line.lstrip().startswith("#"):
                comments.append(line.strip().lstrip("#").strip())
            elif line.strip():
                rows.append(line)
    reader = csv.DictReader(rows)
    need = {"diameter_mm", "percent_passing_by_mass"}
    if not reader.fieldnames or not need <= set(reader.fieldnames):
        raise ValueError(f"{path}: columns must include {sorted(need)}, found {reader.fieldnames}")
    d, p = [], []
    for r in reader:
        d.append(float(r["diameter_mm"]) * 1e-3)
        p.append(float(r["percent_passing_by_mass"]))
    return GradingTable(np.array(d), np.array(p), source="\n".join(comments))


def load_toyoura() -> GradingTable:
    """The Toyoura sand curve at natural scale (approximate; see the CSV header)."""
    return load_grading_csv(TOYOURA_CSV)


def passing_at(table: GradingTable, d_m: Union[float, np.ndarray]) -> Union[float, np.ndarray]:
    """Percent passing by mass at diameter(s) d_m (log-linear; 0 below, 100 above the table)."""
    x = np.log(np.asarray(d_m, dtype=float))
    out = np.interp(x, np.log(table.diameters_m), table.passing_percent, left=0.0, right=100.0)
    return float(out) if np.ndim(out) == 0 else out


def diameter_at(table: GradingTable, percent: float) -> float:
    """D_x: the diameter with `percent` % of the mass finer (log-linear interpolation)."""
    if not 0.0 <= percent <= 100.0:
        raise ValueError(f"percent: must be in [0, 100], found {percent}")
    p, d = table.passing_percent, table.diameters_m
    k = int(np.searchsorted(p, percent, side="left"))
    if k == 0:
        return float(d[0])
    if p[k] == p[k - 1]:
        return float(d[k])
    t = (percent - p[k - 1]) / (p[k] - p[k - 1])
    return float(np.exp(np.log(d[k - 1]) + t * (np.log(d[k]) - np.log(d[k - 1]))))


def scaled(table: GradingTable, factor: float, note: str = "") -> GradingTable:
    """All diameters multiplied by factor (> 0); passing unchanged."""
    if not (np.isfinite(factor) and factor > 0):
        raise ValueError(f"factor: must be finite and > 0, found {factor}")
    src = table.source + (f"\n[scaled x{factor:.12g}]" + (f" {note}" if note else ""))
    return GradingTable(table.diameters_m * factor, table.passing_percent, source=src)


def truncate_below(table: GradingTable, d_cut_m: float) -> GradingTable:
    """Remove all mass finer than d_cut_m and renormalise to 100 %:
    P'(d) = (P(d) - P(d_cut)) / (100 - P(d_cut)) * 100 for d >= d_cut."""
    d, p = table.diameters_m, table.passing_percent
    if not (np.isfinite(d_cut_m) and d_cut_m > 0):
        raise ValueError(f"d_cut_m: must be finite and > 0, found {d_cut_m}")
    if d_cut_m >= d[-1]:
        raise ValueError(f"d_cut_m: {d_cut_m} m removes the whole curve (largest size {d[-1]} m)")
    if d_cut_m <= d[0]:
        return table
    pc = passing_at(table, d_cut_m)
    if pc >= 100.0:
        raise ValueError(f"d_cut_m: nothing is coarser than {d_cut_m} m")
    keep = d > d_cut_m
    nd = np.concatenate([[d_cut_m], d[keep]])
    npct = np.concatenate([[0.0], (p[keep] - pc) / (100.0 - pc) * 100.0])
    npct[-1] = 100.0
    src = table.source + f"\n[truncated below {d_cut_m:.6g} m: removed {pc:.4g} % of the mass, renormalised]"
    return GradingTable(nd, np.clip(npct, 0.0, 100.0), source=src)


# ------------------------------------------------------------------------------ moments

def _bins(table: GradingTable):
    a = table.diameters_m[:-1]
    b = table.diameters_m[1:]
    m = table.mass_fractions
    du = np.log(b / a)
    return a, b, m, du


def _number_moment(table: GradingTable, p: float) -> float:
    """Sum over bins of  m_k/du_k * integral_a^b d^(p-3) du   (proportional to E_N[d^p]·N/M)."""
    a, b, m, du = _bins(table)
    q = p - 3.0
    if q == 0.0:
        integ = du
    else:
        integ = (b ** q - a ** q) / q
    return float(np.sum(m / du * integ))


def _number_weights(table: GradingTable) -> np.ndarray:
    a, b, m, du = _bins(table)
    return m / du * (a ** -3 - b ** -3) / 3.0


def _inverse_number_cdf(table: GradingTable, q: np.ndarray) -> np.ndarray:
    """Diameters at number quantiles q in [0,1) under the bin model."""
    a, b, m, du = _bins(table)
    w = _number_weights(table)
    cw = np.concatenate([[0.0], np.cumsum(w)])
    total = cw[-1]
    target = np.asarray(q, dtype=float) * total
    k = np.clip(np.searchsorted(cw, target, side="right") - 1, 0, len(w) - 1)
    # skip empty bins (w = 0): searchsorted with side="right" already lands on a bin with w>0
    xi = np.where(w[k] > 0, (target - cw[k]) / np.where(w[k] > 0, w[k], 1.0), 0.0)
    xi = np.clip(xi, 0.0, 1.0)
    ia, ib = a[k] ** -3, b[k] ** -3
    return (ia - xi * (ia - ib)) ** (-1.0 / 3.0)


def mean_sizes(table: GradingTable) -> Dict[str, float]:
    """All mean-size definitions of MEAN_DEFINITIONS (m), plus D10, D60 (mass) and Uc."""
    m0 = _number_moment(table, 0.0)
    m1 = _number_moment(table, 1.0)
    m2 = _number_moment(table, 2.0)
    m3 = _number_moment(table, 3.0)
    m4 = _number_moment(table, 4.0)
    d10 = diameter_at(table, 10.0)
    d60 = diameter_at(table, 60.0)
    return {
        "d50_mass": diameter_at(table, 50.0),
        "d50_number": float(_inverse_number_cdf(table, np.array([0.5]))[0]),
        "mean_number_D1_0": m1 / m0,
        "sauter_D3_2": m3 / m2,
        "mean_mass_D4_3": m4 / m3,
        "d10_mass": d10,
        "d60_mass": d60,
        "Uc": d60 / d10,
        "d_min": float(table.diameters_m[0]),
        "d_max": float(table.diameters_m[-1]),
    }


def rescale_to_mean(table: GradingTable, target_m: float, definition: str = "d50_mass") -> Tuple[GradingTable, float]:
    """Scale all diameters so that mean_sizes(table)[definition] == target_m (all the
    definitions are homogeneous of degree 1 in d, so one factor does it)."""
    if definition not in MEAN_DEFINITIONS:
        raise ValueError(f"definition: must be one of {sorted(MEAN_DEFINITIONS)}, found {definition!r}")
    if not (np.isfinite(target_m) and target_m > 0):
        raise ValueError(f"target_m: must be finite and > 0, found {target_m}")
    factor = target_m / mean_sizes(table)[definition]
    return scaled(table, factor, note=f"so that {definition} = {target_m:.6g} m"), factor


def toyoura_campaign3(scale: float = CAMPAIGN3_SCALE, cut_m: float = CAMPAIGN3_CUT_M,
                      target_mean_m: Optional[float] = None, definition: str = "d50_mass",
                      base: Optional[GradingTable] = None) -> Tuple[GradingTable, dict]:
    """Campaign-3 grading: Toyoura x`scale`, sizes below `cut_m` removed (renormalised).

    With target_mean_m (e.g. CAMPAIGN3_MEAN_M = 1.8e-3) the result is then rescaled so that
    the mean of `definition` equals it exactly; the cut size moves with it (reported).
    info holds every mean-size figure before and after, the factor and the final cut."""
    t0 = base if base is not None else load_toyoura()
    t1 = truncate_below(scaled(t0, scale), cut_m)
    info = {
        "scale": scale,
        "cut_m": cut_m,
        "removed_mass_percent": passing_at(scaled(t0, scale), cut_m),
        "means_after_scale_and_cut_m": mean_sizes(t1),
        "definition": definition,
        "rescale_factor": 1.0,
        "final_cut_m": cut_m,
    }
    if target_mean_m is not None:
        t1, f = rescale_to_mean(t1, target_mean_m, definition)
        info.update(rescale_factor=f, final_cut_m=cut_m * f, target_mean_m=target_mean_m,
                    means_after_rescale_m=mean_sizes(t1))
    return t1, info


# ------------------------------------------------------------------------------ sampling

def sample_diameters(table: GradingTable, n: int, seed: Union[int, np.random.Generator, None],
                     method: str = "random") -> np.ndarray:
    """n diameters (m) drawn BY NUMBER from a mass-passing table, reproducibly from `seed`.

    method="random": independent draws. method="stratified": one draw in each of n equal
    number-quantile strata, then shuffled (same distribution, much less sampling noise for
    small n). Conversion mass -> number as in the module docstring."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: must be a positive integer, found {n!r}")
    if method not in ("random", "stratified"):
        raise ValueError(f"method: must be 'random' or 'stratified', found {method!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    if method == "random":
        q = rng.random(int(n))
    else:
        q = (np.arange(int(n)) + rng.random(int(n))) / int(n)
    d = _inverse_number_cdf(table, q)
    if method == "stratified":
        d = d[rng.permutation(int(n))]
    return d


def monodisperse(n: int, d_m: float) -> np.ndarray:
    """n equal diameters (the monodisperse specimens, e.g. d = 1.8 mm in campaigns 2-3)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: must be a positive integer, found {n!r}")
    if not (np.isfinite(d_m) and d_m > 0):
        raise ValueError(f"d_m: must be finite and > 0, found {d_m}")
    return np.full(int(n), float(d_m))


def mass_passing_of_sample(diameters_m: np.ndarray, sizes_m: Sequence[float]) -> np.ndarray:
    """Percent of the sample's mass (sum d^3) in particles with d <= each size."""
    d = np.sort(np.asarray(diameters_m, dtype=float))
    cm = np.concatenate([[0.0], np.cumsum(d ** 3)])
    k = np.searchsorted(d, np.asarray(sizes_m, dtype=float), side="right")
    return 100.0 * cm[k] / cm[-1]


def _report() -> str:
    """Text report of the Toyoura figures (python -m studies.physics.grading)."""
    t0 = load_toyoura()
    lines = ["Toyoura curve (natural scale): " +
             ", ".join(f"{k}={v * 1e3:.4f} mm" if k != "Uc" else f"Uc={v:.3f}" for k, v in mean_sizes(t0).items())]
    t1, info = toyoura_campaign3()
    lines.append(f"x{info['scale']:g}, cut below {info['cut_m'] * 1e3:.3f} mm "
                 f"(removes {info['removed_mass_percent']:.2f} % of the mass):")
    for k, v in info["means_after_scale_and_cut_m"].items():
        lines.append(f"  {k:11s} {v * 1e3:.4f} mm" if k != "Uc" else f"  {k:11s} {v:.4f}")
    for dfn in MEAN_DEFINITIONS:
        _, inf2 = toyoura_campaign3(target_mean_m=CAMPAIGN3_MEAN_M, definition=dfn)
        lines.append(f"  rescale so {dfn} = 1.8 mm: factor {inf2['rescale_factor']:.5f}, cut -> "
                     f"{inf2['final_cut_m'] * 1e3:.4f} mm, d50_mass -> {inf2['means_after_rescale_m']['d50_mass'] * 1e3:.4f} mm, "
                     f"mean_number_D1_0 -> {inf2['means_after_rescale_m']['mean_number_D1_0'] * 1e3:.4f} mm")
    return "\n".join(lines)


if __name__ == "__main__":
    print(_report())
