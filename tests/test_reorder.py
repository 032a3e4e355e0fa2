"""Spatial reordering of the particle slots (options(reorder=True)): the motion is bitwise the
same as without it, through neighbour rebuilds, walls, checkpoints and any thread count; sums
over contacts (stress) agree to round-off. Particles are shuffled first, so that the Morton
order really moves them."""
import numpy as np
import pytest

import engine_ext as ee
from engine_ext import state_io

from test_engine import dense500  # noqa: F401  (the cached 500-sphere K0 specimen)

MAT = dict(young_Pa=1e9, mu=0.5, mu_rolling=0.3, restitution=0.3)
PATH = dict(frequency_hz=50.0, ramp_cycles=0.0, gxy=0.3)   # large strain: dozens of rebuilds


def _shuffled(p):
    k = np.random.default_rng(7).permutation(len(p["radii_m"]))
    return p["positions_m"][k], p["radii_m"][k], p["cell_H_m"]


def _sim(p, **opt):
    x, r, H = _shuffled(p)
    return ee.simulation(x, r, H, material=ee.material(**MAT), options=ee.options(**opt))


def _motion(sim):
    c = sim.contacts()
    return [sim.positions_m, sim.velocities_m_per_s, sim.spins_rad_per_s, sim.forces_N, sim.torques_Nm,
            c["i"], c["j"], c["force_on_i_N"], c["rolling_moment_on_i_Nm"]]


def _assert_bitwise(a, b):
    for u, v in zip(a, b):
        assert u.shape == v.shape and np.array_equal(u, v)


def test_reordered_motion_is_bitwise_the_same_and_stress_agrees_to_round_off(dense500):  # noqa: F811
    """12000 steps of CV shear to gamma = 0.3 at 50 Hz (> 10 rebuilds): positions, velocities,
    spins, forces, torques and contact forces bitwise equal with and without reordering, at 1
    and 2 threads; the stress within 1e-13 of its norm; the slots really permuted."""
    runs = {}
    for reorder, threads in ((False, 1), (True, 1), (True, 2)):
        sim = _sim(dense500, reorder=reorder, threads=threads)
        sim.set_strain_path(ee.strain_path(**PATH))
        sim.run(12000)
        runs[reorder, threads] = sim
    base = runs[False, 1]
    assert base.neighbor_rebuilds > 10
    st = runs[True, 1].get_state()
    assert "particle_id" in st and not np.array_equal(st["particle_id"], np.arange(len(st["particle_id"])))
    for key in ((True, 1), (True, 2)):
        _assert_bitwise(_motion(base), _motion(runs[key]))
        s0, s1 = base.stress_Pa(), runs[key].stress_Pa()
        assert np.abs(s1 - s0).max() <= 1e-13 * np.abs(s0).max()
    assert np.array_equal(runs[True, 1].stress_Pa(), runs[True, 2].stress_Pa())  # threads: fixed chunks


def test_reordered_checkpoint_resumes_bitwise_and_maps_to_the_users_order(dense500):  # noqa: F811
    """A reordered run saved mid-way and resumed (reorder on) repeats the uninterrupted run bit for
    bit, stress included; the same state in the user's order (state_io.in_particle_order) resumed
    without reordering gives the same motion bitwise."""
    def start():
        sim = _sim(dense500, reorder=True)
        sim.set_strain_path(ee.strain_path(**PATH))
        return sim
    full = start()
    full.run(6000)
    part = start()
    part.run(2500)
    state = part.get_state()
    again = start()
    again.set_state(state)
    again.run(3500)
    _assert_bitwise(_motion(full) + [full.stress_Pa()], _motion(again) + [again.stress_Pa()])
    plain = _sim(dense500, reorder=False)
    plain.set_strain_path(ee.strain_path(**PATH))
    plain.set_state(state_io.in_particle_order(state))
    assert np.array_equal(plain.positions_m, part.positions_m)
    plain.run(3500)
    _assert_bitwise(_motion(full), _motion(plain))


def test_reordering_with_walls_keeps_the_motion_and_the_wall_forces_bitwise():
    """300 spheres thrown down at 1 m/s under gravity onto a bottom wall in a cell periodic in x and y (the
    particles fall through many rebuilds): motion and wall force bitwise equal with and
    without reordering (the wall list is summed in particle-id order)."""
    rng = np.random.default_rng(3)
    d = 1e-3
    H = np.diag([8 * d, 8 * d, 40 * d])
    grid = np.array([(i, j, k) for k in range(8) for j in range(6) for i in range(6)], float)[:300]
    x = (grid + 0.5) * np.array([8 * d / 6, 8 * d / 6, 1.3 * d]) + np.array([0, 0, 2 * d])
    x += rng.uniform(-0.1, 0.1, x.shape) * d
    r = np.full(len(x), 0.5 * d) * rng.uniform(0.9, 1.0, len(x))
    def rng2(n):
        return np.random.default_rng(4).uniform(-0.1, 0.1, (n, 3))
    out = []
    for reorder in (False, True):
        sim = ee.simulation(x, r, H, periodic=(True, True, False), material=ee.material(**MAT),
                            options=ee.options(reorder=reorder, gravity_m_per_s2=(0.0, 0.0, -9.81)),
                            walls=[ee.wall(0.0, +1)])
        sim.velocities_m_per_s = np.tile([0.0, 0.0, -1.0], (len(r), 1)) + rng2(len(r))
        sim.run(60000)
        out.append((sim, _motion(sim) + [np.asarray(sim.wall_forces_N()), sim.wall_contacts()["particle"]]))
    assert out[0][0].neighbor_rebuilds > 5 and len(out[0][0].wall_contacts()["particle"]) >= 3
    _assert_bitwise(out[0][1], out[1][1])


def test_reorder_option_is_validated_and_reported():
    """The option reads back, and an unknown option name is refused naming it."""
    assert ee.options(reorder=True).reorder is True
    with pytest.raises(ValueError, match="reordr"):
        ee.options(reordr=True)
