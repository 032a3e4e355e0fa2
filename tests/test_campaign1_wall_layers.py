"""The box specimen's wall-layer measure (studies.campaign1.box.wall_layer_profile and
global_void_ratio_of_a_box) on a simple cubic packing whose solid fraction is known exactly."""
import math

import numpy as np
import pytest

from studies.campaign1 import box

D = 4e-4
K = 8                                   # spheres per edge


def _cubic():
    g = (np.arange(K) + 0.5) * D
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return x, np.full(len(x), 0.5 * D), np.full(3, K * D)


def test_profile_recovers_the_known_solid_fraction_and_wall_layer():
    x, r, L = _cubic()
    n = 400_000
    prof = box.wall_layer_profile(x, r, L, n_points=n, seed=1)
    f = math.pi / 6.0                   # touching spheres on a cubic lattice
    sigma = math.sqrt(f * (1 - f) / n)
    assert prof["solid"].mean() == pytest.approx(f, abs=4 * sigma)
    assert prof["box_d"] == pytest.approx([K] * 3)
    # the same box size gives back its own whole-box e, for any split of layer and interior
    for cut in (0.5, 1.0, 2.0):
        eg, ei = box.global_void_ratio_of_a_box(prof, float(K), cut)
        assert eg == pytest.approx(1.0 / f - 1.0, abs=6 * sigma * (1 / f) ** 2)
    # the lattice is periodic in d from the wall: a cut at a whole number of layers sees no deficit
    eg25, ei = box.global_void_ratio_of_a_box(prof, 25.0, 1.0)
    assert eg25 == pytest.approx(ei, abs=0.01)
