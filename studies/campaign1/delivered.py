"""The strain a boundary delivers to the material: for the particles of a central cube, the
best-fit affine deformation (least squares of displacement against position) over cycles at
full amplitude, against the imposed F of the cell or the box's walls, component by component.

Strains are compared as the symmetric part of the displacement gradient G = F - I relative to
the start of the cycle (rotation is not strain): normal strains e_ii, and engineering shears
gamma_ij = G_ij + G_ji. For each component with an imposed amplitude, the delivered-to-imposed
ratio is the least-squares slope through zero of delivered against imposed over the cycle's
samples. gamma_ratio and eps_ratio pool the shear and the normal components of the path.

In a periodic cell the particles' positions are unwrapped through the cell's fractional
coordinates; in the box they are what they are."""
from __future__ import annotations

import math

import numpy as np

from studies.campaign1.paths import make_strain_path

REGIONS = {"cube9": ((0.05,) * 3, (0.95,) * 3),     # the thesis's central 9 mm of its 10 mm box
           "half": ((0.25,) * 3, (0.75,) * 3)}      # the central half along each edge
NORMAL = (("exx", 0, 0), ("eyy", 1, 1), ("ezz", 2, 2))
SHEAR = (("gxy", 1, 0), ("gyz", 1, 2), ("gzx", 0, 2))
MIN_SHARE = 0.05     # a component counts as imposed when its amplitude is >= 5 % of the path's largest


def affine_fit(X0, X):
    """G (3x3) minimising sum |X - X0 - G (X0 - mean X0) - t|^2 over the particles."""
    A = X0 - X0.mean(axis=0)
    U = (X - X0) - (X - X0).mean(axis=0)
    return np.linalg.lstsq(A, U, rcond=None)[0].T


def _components(G):
    S = 0.5 * (G + G.T)
    return {**{k: S[i, j] for k, i, j in NORMAL}, **{k: G[i, j] + G[j, i] for k, i, j in SHEAR}}


class Tracker:
    """Unwrapped positions of a fixed set of particles (periodic axes through fractional
    coordinates)."""

    def __init__(self, sim, region):
        H = np.asarray(sim.cell_H_m)
        s = np.linalg.solve(H, np.asarray(sim.positions_m).T).T
        self.periodic = np.asarray(sim.periodic, bool)
        s = np.where(self.periodic, s - np.floor(s), s)
        lo, hi = region
        self.ids = np.nonzero(np.all((s >= lo) & (s < hi), axis=1))[0]
        self.s = s[self.ids]

    def positions(self, sim):
        H = np.asarray(sim.cell_H_m)
        s = np.linalg.solve(H, np.asarray(sim.positions_m)[self.ids].T).T
        ds = s - self.s
        ds = np.where(self.periodic, ds - np.round(ds), ds)
        self.s = self.s + ds
        return self.s @ H.T


def measure(sim, amp, frequency_hz, cycles=2, samples_per_cycle=32, regions=REGIONS):
    """Runs the path at full amplitude (no ramp) from the simulation's state for `cycles`
    cycles and returns {region: {cycle: {component: ratio, 'gamma_ratio', 'eps_ratio',
    'imposed_amplitude', 'delivered_amplitude', 'n_particles'}}} and p' at the end of each
    cycle (kPa, the whole specimen)."""
    sim.set_strain_path(make_strain_path(amp, frequency_hz, ramp_cycles=0.0, start_time_s=float(sim.time_s),
                                         liquefaction_p_Pa=1.0))
    dt, t0 = float(sim.dt_s), float(sim.time_s)
    trackers = {k: Tracker(sim, r) for k, r in regions.items()}
    out = {k: {} for k in regions}
    p_end = []
    for c in range(int(cycles)):
        H_start = np.asarray(sim.cell_H_m).copy()
        X_start = {k: tr.positions(sim) for k, tr in trackers.items()}
        imp, dlv = [], {k: [] for k in regions}
        for j in range(1, int(samples_per_cycle) + 1):
            target = t0 + (c + j / samples_per_cycle) / frequency_hz
            n = int(round((target - float(sim.time_s)) / dt))
            if n > 0:
                _, stop = sim.run(n)
                if stop == "liquefied":
                    break
            imp.append(_components(np.asarray(sim.cell_H_m) @ np.linalg.inv(H_start) - np.eye(3)))
            for k, tr in trackers.items():
                dlv[k].append(_components(affine_fit(X_start[k], tr.positions(sim))))
        p_end.append(float(np.trace(np.asarray(sim.stress_Pa())) / 3e3))
        for k in regions:
            out[k][str(c + 1)] = ratios(imp, dlv[k], n_particles=len(trackers[k].ids))
    return out, p_end


def ratios(imposed, delivered, n_particles=None):
    """Per-component and pooled least-squares slopes of delivered against imposed samples."""
    names = [k for k, _, _ in NORMAL + SHEAR]
    I = {k: np.array([s[k] for s in imposed]) for k in names}
    D = {k: np.array([s[k] for s in delivered]) for k in names}
    amp = {k: float(np.max(np.abs(I[k]))) if len(I[k]) else 0.0 for k in names}
    big = max(amp.values()) if amp else 0.0
    on = [k for k in names if big > 0 and amp[k] >= MIN_SHARE * big]
    res = {k: float(np.dot(D[k], I[k]) / np.dot(I[k], I[k])) for k in on}

    def pooled(group):
        ks = [k for k, _, _ in group if k in on]
        if not ks:
            return None
        num = sum(float(np.dot(D[k], I[k])) for k in ks)
        den = sum(float(np.dot(I[k], I[k])) for k in ks)
        return num / den

    res.update(gamma_ratio=pooled(SHEAR), eps_ratio=pooled(NORMAL),
               imposed_amplitude={k: amp[k] for k in on},
               delivered_amplitude={k: float(np.max(np.abs(D[k]))) for k in on},
               delivered_off_path={k: float(np.max(np.abs(D[k]))) for k in names if k not in on},
               n_particles=n_particles)
    return res


def nde_from_rows(t_s, stress_kPa, F, p0_kPa):
    """NDE = W / p'0 with W = int sigma : D dt (Eq. 2.2), D = sym(dF F^-1)/dt, from sampled
    stress (n x 3 x 3, compression-positive, kPa) and F (n x 3 x 3), by the trapezoidal rule on
    the samples. Compression-positive: the strain rate enters with a minus sign."""
    W = 0.0
    out = [0.0]
    for k in range(1, len(t_s)):
        dF = F[k] - F[k - 1]
        Fm = 0.5 * (F[k] + F[k - 1])
        dE = dF @ np.linalg.inv(Fm)
        dE = -0.5 * (dE + dE.T)                      # compression-positive strain increment
        sm = 0.5 * (stress_kPa[k] + stress_kPa[k - 1])
        W += float(np.sum(sm * dE))
        out.append(W / p0_kPa)
    return np.asarray(out)


def finite(x):
    return x if x is not None and math.isfinite(x) else None
