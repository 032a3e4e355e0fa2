"""Campaign 1's principal directions and interior void ratio (studies.campaign1.directions,
measures.interior_void_ratio), against independent computations: numpy's eigenvectors of the
in-plane block, a pure shear whose compressive axis is known, and the octants of a periodic
specimen that must share its particles exactly."""
import math

import numpy as np
import pytest

from studies.campaign1 import directions as D
from studies.campaign1.measures import ROSE_PLANES, interior_void_ratio


def test_plane_angle_is_the_major_eigenvector_of_the_in_plane_block():
    rng = np.random.default_rng(3)
    for _ in range(200):
        A = rng.normal(size=(3, 3))
        T = A + A.T
        for pl, (a, b) in ROSE_PLANES.items():
            w, v = np.linalg.eigh(T[np.ix_([a, b], [a, b])])
            ref = math.degrees(math.atan2(v[1, -1], v[0, -1]))
            ref = (ref + 90.0) % 180.0 - 90.0            # an axis: fold to [-90, 90)
            got = float(D.plane_angle_deg(T, pl))
            assert -90.0 < got <= 90.0
            diff = (got - ref + 90.0) % 180.0 - 90.0
            assert abs(diff) < 1e-9, (pl, got, ref)


def test_strain_sign_puts_the_compressive_axis_of_a_positive_shear_at_minus_45_degrees():
    """gxy = F[1,0] > 0 (u_y grows along x) stretches along (1, 1) and shortens along (1, -1): the
    compression-positive major strain on plane xy lies at -45 degrees."""
    c = {k: np.zeros(2) for k in ("t_s", "sxx_kPa", "syy_kPa", "szz_kPa", "sxy_kPa", "syz_kPa", "szx_kPa",
                                  "exx", "eyy", "ezz", "gxy", "gyz", "gzx")}
    c["gxy"] = np.array([0.0, 1e-3])
    T = D.tensors(c)
    assert float(D.plane_angle_deg(T["eps"][1], "xy")) == pytest.approx(-45.0, abs=1e-9)
    assert float(D.plane_angle_deg(T["d_eps"][1], "xy")) == pytest.approx(-45.0, abs=1e-9)


class _Cell:
    def __init__(self, x, r, H):
        self.positions_m, self.radii_m, self.cell_H_m, self.periodic = x, r, H, (True, True, True)


def test_octants_of_a_periodic_cell_share_its_particles_and_its_void_ratio():
    """Each particle (centres anywhere, also outside the primary cell) falls in exactly one octant,
    so the octants' solid volumes add up to the specimen's, and their harmonic mean e is its e."""
    rng = np.random.default_rng(5)
    H = np.array([[2e-3, 3e-4, 0.0], [0.0, 2.2e-3, 0.0], [1e-4, 0.0, 1.9e-3]])
    x = (rng.uniform(-0.5, 1.5, (300, 3))) @ H.T
    r = rng.uniform(1e-4, 2e-4, 300)
    V = abs(np.linalg.det(H))
    e_all = V / np.sum(4 / 3 * np.pi * r ** 3) - 1.0
    vs, n = 0.0, 0
    for k in range(8):
        lo = tuple(0.5 * ((k >> i) & 1) for i in range(3))
        e, m = interior_void_ratio(_Cell(x, r, H), (lo, tuple(a + 0.5 for a in lo)))
        vs += (V / 8) / (1.0 + e)
        n += m
    assert n == 300
    assert V / vs - 1.0 == pytest.approx(e_all, rel=1e-12)
