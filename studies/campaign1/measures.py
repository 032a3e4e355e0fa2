"""Campaign 1's measures: the time-series columns (unit and meaning each), one output row,
the contact-normal roses and the phase-transformation tracker. Compression-positive."""
from __future__ import annotations

import math

import numpy as np

from studies.campaign1.config import CAMPAIGN as C
from studies.core.runner import Column, column_index
from studies.physics.fabric import (ROSE_BIN_DEG, ROSE_PLANES, deviator_fabric, principal_values_desc,  # noqa: F401
                                    rose, shear_rate_of, von_mises)

# rose snapshots: cycle positions (0 = before loading; 0.25..1 = 1st cycle, 10.25..11 = 11th)
ROSE_CYCLES = (0.0, 0.25, 0.5, 0.75, 1.0, 10.25, 10.5, 10.75, 11.0)

COLUMNS = [Column(*c) for c in (
    ("t_s", "s", "time since the start of the strain path"),
    ("cycle", "-", "(t - t0) * f"),
    ("step", "-", "engine step count since the start of the path"),
    ("sxx_kPa", "kPa", "sigma_xx (compression-positive)"),
    ("syy_kPa", "kPa", "sigma_yy"),
    ("szz_kPa", "kPa", "sigma_zz (vertical)"),
    ("sxy_kPa", "kPa", "tau_xy (symmetric part of the Love-Weber stress, compression-positive sign)"),
    ("syz_kPa", "kPa", "tau_yz"),
    ("szx_kPa", "kPa", "tau_zx"),
    ("p_kPa", "kPa", "p' = tr(sigma)/3"),
    ("q_kPa", "kPa", "q = sigma_1 - sigma_3 (principal stress difference)"),
    ("sv_minus_sh_kPa", "kPa", "sigma_v - sigma_h = sigma_zz - (sigma_xx + sigma_yy)/2"),
    ("K0", "-", "(sigma_xx + sigma_yy) / (2 sigma_zz)"),
    ("ESRR", "-", "1 - p'/p'0 (Eq. 4.19)"),
    ("von_mises_kPa", "kPa", "Eq. 4.21"),
    ("exx", "-", "eps_x = -ln F[0,0] (compression-positive)"),
    ("eyy", "-", "eps_y = -ln F[1,1]"),
    ("ezz", "-", "eps_z = -ln F[2,2]"),
    ("gxy", "-", "gamma_xy = F[1,0] (u_y along x)"),
    ("gyz", "-", "gamma_yz = F[1,2] (u_y along z)"),
    ("gzx", "-", "gamma_zx = F[0,2] (u_x along z)"),
    ("eps_eqv", "-", "accumulated equivalent strain eps*_eqv (Eq. 4.18, engine accumulator)"),
    ("W_Pa", "J/m3", "W = int sigma':d eps (Eq. 2.2, trapezoidal, engine accumulator)"),
    ("NDE", "-", "W / p'0"),
    ("Z", "-", "coordination number 2Nc/Np (Eq. 2.6)"),
    ("Zm", "-", "mechanical coordination number (Eq. 4.22)"),
    ("N0_frac", "-", "share of particles with no contact"),
    ("N1_frac", "-", "share of particles with one contact"),
    ("f_s", "-", "share of sliding contacts"),
    ("f_r", "-", "share of contacts at the rolling limit"),
    ("Phi_d", "-", "deviator fabric (Eq. 2.10)"),
    ("Phi1", "-", "major principal value of the fabric Phi_ij = <n_i n_j> (Eq. 2.8)"),
    ("Phi2", "-", "intermediate principal fabric value"),
    ("Phi3", "-", "minor principal fabric value"),
    ("I", "-", "inertial number gamma_dot d sqrt(rho/p') (Eq. 3.32), gamma_dot = D1 - D3 of the cell"),
    ("mean_overlap", "-", "mean s_n/d over force-carrying contacts"),
    ("max_overlap", "-", "max s_n/d"),
    ("n_contacts", "-", "force-carrying contacts"),
    ("rattler_frac", "-", "share of rattlers: particles with fewer than 2 contacts (N0 + N1; Zm leaves them out)"),
    ("Phi_xx", "-", "fabric tensor Phi_ij = <n_i n_j> (Eq. 2.8), component xx (stored so that its directions can be "
     "recomputed)"),
    ("Phi_yy", "-", "fabric tensor, component yy"),
    ("Phi_zz", "-", "fabric tensor, component zz"),
    ("Phi_xy", "-", "fabric tensor, component xy"),
    ("Phi_yz", "-", "fabric tensor, component yz"),
    ("Phi_zx", "-", "fabric tensor, component zx"),
)]
COLUMN_NAMES = [c.name for c in COLUMNS]
COL = column_index(COLUMNS)


def measure_row(sim, H0_inv, p0_Pa, frequency_hz):
    s = np.asarray(sim.stress_Pa())
    s = 0.5 * (s + s.T)
    p = float(np.trace(s) / 3.0)
    sp = principal_values_desc(s)
    cs = sim.contact_stats()
    fab = np.asarray(cs["fabric"])
    fab = 0.5 * (fab + fab.T)
    phi = principal_values_desc(fab)
    F = np.asarray(sim.cell_H_m) @ H0_inv
    acc = sim.accumulators()
    n = float(cs["n_particles"])
    rate = shear_rate_of(np.asarray(sim.velocity_gradient_per_s))
    I = rate * C.diameter_m * math.sqrt(C.density_kg_m3 / p) if p > 0 else float("inf")   # Eq. 3.32
    t = float(sim.time_s)
    row = [t, t * frequency_hz, float(sim.step_count),
           s[0, 0] / 1e3, s[1, 1] / 1e3, s[2, 2] / 1e3, s[0, 1] / 1e3, s[1, 2] / 1e3, s[2, 0] / 1e3,
           p / 1e3, (sp[0] - sp[2]) / 1e3, (s[2, 2] - 0.5 * (s[0, 0] + s[1, 1])) / 1e3,
           (s[0, 0] + s[1, 1]) / (2 * s[2, 2]) if s[2, 2] != 0 else float("nan"),
           1.0 - p / p0_Pa, von_mises(s) / 1e3,
           0.0 - math.log(F[0, 0]), 0.0 - math.log(F[1, 1]), 0.0 - math.log(F[2, 2]), F[1, 0], F[1, 2], F[0, 2],
           float(acc["eqv_strain"]), float(acc["work_per_volume_Pa"]), float(acc["work_per_volume_Pa"]) / p0_Pa,
           float(cs["Z"]), float(cs["Zm"]), cs["n0"] / n, cs["n1"] / n,
           float(cs["sliding_fraction"]), float(cs["rolling_limit_fraction"]),
           deviator_fabric(phi) if cs["n_contacts"] else 0.0, phi[0], phi[1], phi[2], I,
           float(cs["mean_overlap_ratio"]), float(cs["max_overlap_ratio"]), float(cs["n_contacts"]),
           (cs["n0"] + cs["n1"]) / n,
           fab[0, 0], fab[1, 1], fab[2, 2], fab[0, 1], fab[1, 2], fab[2, 0]]
    return row


def collapse_index(p_kPa):
    """The output at the start of the interval with the largest drop of log10 p' (the sudden
    onset of liquefaction), or None: the stop step itself has already lost the network."""
    pp = np.maximum(np.asarray(p_kPa, dtype=float), 1e-12)
    return int(np.argmin(np.diff(np.log10(pp)))) if len(pp) >= 2 else None


INNER_CUBE = ((0.25, 0.25, 0.25), (0.75, 0.75, 0.75))  # fractional cell coordinates: the central half


def interior_void_ratio(sim, cube=None):
    """(e, particles) of the inner cube (fractional cell coordinates, default the central half
    along each edge), by particle centres: the cube's volume over the solid volume of the
    particles whose centres lie in it, minus one. For walls, the value away from their layers."""
    lo, hi = cube or INNER_CUBE
    H = np.asarray(sim.cell_H_m)
    x = np.asarray(sim.positions_m)
    s = np.linalg.solve(H, x.T).T
    s = s - np.floor(s) if all(sim.periodic) else s
    inside = np.all((s >= lo) & (s < hi), axis=1)
    r = np.asarray(sim.radii_m)[inside]
    Vc = abs(np.linalg.det(H)) * float(np.prod(np.subtract(hi, lo)))
    Vs = float(np.sum(4.0 / 3.0 * np.pi * r ** 3))
    return (Vc / Vs - 1.0 if Vs > 0 else float("nan")), int(inside.sum())


def rose_data(sim):
    """The contact-normal roses of all contacts (studies.physics.fabric.rose)."""
    c = sim.contacts()
    return rose(c["normal"], c["normal_force_N"])


class PTTracker:
    """Phase transformation (operational definition, documented in the README): the first
    output, with ESRR > 0.1, at which p' has risen by more than 1 % of p'0 over the last
    eighth of a cycle while q/p' also rose (undrained dilative turn). Until then the
    running maximum of I is 'max_inertial_number' (before PT)."""

    def __init__(self, outputs_per_cycle):
        self.window = max(1, int(round(outputs_per_cycle / 8.0)))
        self.pt_index = None
        self.max_I_before = 0.0
        self.max_I_all = 0.0

    def update(self, rows, k, p0_kPa, liquefaction_kPa):
        r = rows[k]
        I = r[COL["I"]]
        if r[COL["p_kPa"]] > liquefaction_kPa and math.isfinite(I):
            self.max_I_all = max(self.max_I_all, I)
            if self.pt_index is None:
                self.max_I_before = max(self.max_I_before, I)
        if self.pt_index is None and k >= self.window:
            a = rows[k - self.window]
            pa, pb = a[COL["p_kPa"]], r[COL["p_kPa"]]
            if r[COL["ESRR"]] > 0.1 and pb - pa > 0.01 * p0_kPa and pa > 0 and pb > 0 \
                    and r[COL["q_kPa"]] / pb > a[COL["q_kPa"]] / pa:
                self.pt_index = k

    def to_json(self):
        return dict(window=self.window, pt_index=self.pt_index, max_I_before=self.max_I_before,
                    max_I_all=self.max_I_all)

    @classmethod
    def from_json(cls, d, outputs_per_cycle):
        t = cls(outputs_per_cycle)
        t.window, t.pt_index = d["window"], d["pt_index"]
        t.max_I_before, t.max_I_all = d["max_I_before"], d["max_I_all"]
        return t



