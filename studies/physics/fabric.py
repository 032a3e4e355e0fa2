"""Fabric and stress measures shared by the campaigns (thesis ch. 2): principal values, the
deviator fabric (Eq. 2.10), the von Mises stress (Eq. 4.21), the shear rate of a velocity
gradient and the contact-normal roses, for all contacts or a weighted subset (a measurement
cube)."""
from __future__ import annotations

import math

import numpy as np

ROSE_PLANES = {"xy": (0, 1), "yz": (1, 2), "zx": (2, 0)}
ROSE_BIN_DEG = 10.0


def principal_values_desc(M):
    return np.sort(np.linalg.eigvalsh(0.5 * (M + M.T)))[::-1]


def deviator_fabric(phi):
    """Eq. 2.10 from the principal fabric values."""
    a, b, c = phi
    return math.sqrt(((a - b) ** 2 + (b - c) ** 2 + (c - a) ** 2) / 2.0)


def von_mises(s):
    return math.sqrt(0.5 * ((s[0, 0] - s[1, 1]) ** 2 + (s[1, 1] - s[2, 2]) ** 2 + (s[2, 2] - s[0, 0]) ** 2
                            + 6.0 * (s[0, 1] ** 2 + s[1, 2] ** 2 + s[2, 0] ** 2)))


def shear_rate_of(L):
    w = np.linalg.eigvalsh(0.5 * (L + L.T))
    return float(w[-1] - w[0])


def rose(normals, normal_force_N, weights=None, bin_deg=ROSE_BIN_DEG):
    """Contact normals projected on the xy, yz and zx planes, bin_deg bins over [0, 180) (n and -n
    are one direction): per bin the (weighted) share of contacts and the mean projected normal
    force |F_n| |n_proj| (N). Plane 'xy': angle from +x towards +y; 'yz': from +y towards +z;
    'zx': from +z towards +x."""
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    fn = np.asarray(normal_force_N, dtype=float).reshape(-1)
    w = np.ones(len(fn)) if weights is None else np.asarray(weights, dtype=float)
    nb = int(round(180.0 / bin_deg))
    out = {"n_contacts": int(len(fn)) if weights is None else float(w.sum()), "bin_edges_deg": [bin_deg * k for k in range(nb + 1)]}
    for name, (a, b) in ROSE_PLANES.items():
        u, v = n[:, a], n[:, b]
        ang = np.degrees(np.arctan2(v, u)) % 180.0
        proj = np.hypot(u, v)
        idx = np.minimum((ang // bin_deg).astype(int), nb - 1)
        cnt = np.bincount(idx, weights=w, minlength=nb)
        fsum = np.bincount(idx, weights=w * fn * proj, minlength=nb)
        out[name] = {"share": (cnt / max(w.sum(), 1e-300)).tolist(),
                     "mean_projected_normal_force_N": np.where(cnt > 0, fsum / np.maximum(cnt, 1e-300), 0.0).tolist()}
    return out


def major_direction(M):
    """Unit eigenvector of the largest eigenvalue of the symmetric part of M."""
    w, v = np.linalg.eigh(0.5 * (M + M.T))
    return v[:, -1]


def axis_angle_deg(a, b):
    """Angle between two axes (directions without sense), in [0, 90] degrees."""
    c = abs(float(np.dot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(math.acos(min(1.0, c)))
