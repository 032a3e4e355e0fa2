"""Walls a scene can use (issue 8, part 2): plane walls of any normal, cell-face boxes that deform
with F(t), cylinders, wall controllers, gravity and the stresses of walled scenes, with their
bad-input refusals. Each test states the fact and the tolerance it asserts."""
import math

import numpy as np
import pytest

import engine_ext as ee

G = 9.81


def grid_cloud(n_per_axis, spacing_m, radius_m, origin=(0.0, 0.0, 0.0), jitter=0.0, seed=0):
    """Non-overlapping spheres on a jittered cubic grid (spacing > 2 r (1 + jitter))."""
    rng = np.random.default_rng(seed)
    idx = np.stack(np.meshgrid(*[np.arange(k) for k in n_per_axis], indexing="ij"), -1).reshape(-1, 3)
    x = np.asarray(origin) + (idx + 0.5) * spacing_m + jitter * radius_m * rng.uniform(-1, 1, idx.shape)
    return x, np.full(len(x), radius_m)


def mat(**kw):
    base = dict(young_Pa=1e8, density_kg_m3=2650, restitution=0.3, mu=0.5, mu_rolling=0.3)
    base.update(kw)
    return ee.material(**base)


# ---------------------------------------------------------------- plane walls of any normal ---
@pytest.mark.parametrize("theta_deg, rolls", [(10.0, False), (25.0, True)])
def test_sphere_on_a_tilted_plane_rests_or_rolls_by_the_rolling_limit(theta_deg, rolls):
    """A sphere on a plane tilted by theta (normal (sin, 0, cos)), mu = 0.5, mu_r = 0.3: it stays
    put while tan theta < mu_r, and otherwise rolls without sliding at
    a = g (sin theta - mu_r cos theta) / (1 + I/(m r^2)) (rolling moment at its limit mu_r R_r F_n):
    measured within 2 %."""
    th = math.radians(theta_deg)
    n = np.array([math.sin(th), 0.0, math.cos(th)])
    r, L = 1e-3, 0.05
    x0 = np.array([0.5 * L, 0.5 * L, 0.5 * L])
    wall = ee.plane_wall(x0 - r * n, n, young_Pa=1e8, mu=0.5, mu_rolling=0.3)
    sim = ee.simulation(x0[None, :], [r], np.eye(3) * L, material=mat(), periodic=(False, False, False),
                        walls=[wall], options=ee.options(gravity_m_per_s2=(0.0, 0.0, -G)))
    sim.run(20000)  # settle onto the plane
    down = np.array([math.cos(th), 0.0, -math.sin(th)])  # down the slope
    s0, t0 = float(sim.positions_m[0] @ down), sim.time_s
    sim.run(10000)
    s1, t1 = float(sim.positions_m[0] @ down), sim.time_s
    sim.run(10000)
    s2, t2 = float(sim.positions_m[0] @ down), sim.time_s
    if not rolls:
        assert abs(s2 - s0) < 1e-9  # at rest (elastic creep only)
        return
    a_meas = 2 * ((s2 - s1) / (t2 - t1) - (s1 - s0) / (t1 - t0)) / (t2 - t0)
    a_theory = G * (math.sin(th) - 0.3 * math.cos(th)) / 1.4
    assert a_meas == pytest.approx(a_theory, rel=0.02)
    c = sim.wall_contacts()
    assert len(c["sliding"]) == 1 and c["sliding"][0] == 0  # rolling, not sliding


# ---------------------------------------------------------------- a box of six cell faces -----
def _box_specimen(n_side=5, r=2e-4, spacing=4.6e-4):
    x, rad = grid_cloud((n_side,) * 3, spacing, r, jitter=0.1)
    H = np.eye(3) * n_side * spacing
    sim = ee.simulation(x, rad, H, material=ee.material(young_Pa=1e8, density_kg_m3=2667, restitution=0.3, mu=0.5,
                                                        mu_rolling=0.35),
                        periodic=(False, False, False), walls=ee.box_walls(young_Pa=1e9),
                        options=ee.options(local_damping=0.3))
    return sim


def test_box_of_cell_faces_consolidates_and_its_two_stresses_agree():
    """Six frictionless cell-face walls compress a loose packing isotropically (servo on p' by the
    cell: the particles are not carried, the walls push them) to 20 kPa. At equilibrium the
    wall-force (boundary) stress and the Love-Weber stress over all contacts agree within 2 % of
    p', and each face's F_n/A is its normal stress component within 3 %."""
    sim = _box_specimen()
    sim.set_stress_servo(ee.stress_servo(2e4, axes=(True, True, True), on_mean_stress=True,
                                         max_strain_rate_per_s=20.0, stress_tolerance=5e-3, hold_steps=20))
    steps, stop = sim.run(400000)
    assert stop == "servo_converged", (steps, sim.stress_Pa())
    sim.set_velocity_gradient(np.zeros((3, 3)))
    sim.run(2000)
    lw, wall = sim.stress_Pa(), sim.boundary_stress_Pa()
    p = np.trace(lw) / 3
    assert p == pytest.approx(2e4, rel=0.05)
    assert np.abs(lw - wall).max() < 0.02 * p
    ws = sim.wall_stresses()
    for k, w in enumerate(ws):
        axis = k // 2
        assert w["normal_stress_Pa"] == pytest.approx(wall[axis, axis], rel=0.03)


def test_box_follows_a_strain_path_and_keeps_its_volume():
    """The campaign-1 Rayleigh RSN = 1 path (pure shear + gamma_zx) on the box: the cell is
    F(t) H0 to 1e-12 and its volume det H0 to 1e-12 over a cycle; the walls stay its faces
    (their stresses are finite and reported with the inner-cube Love-Weber stress)."""
    sim = _box_specimen()
    sim.set_stress_servo(ee.stress_servo(2e4, axes=(True, True, True), on_mean_stress=True,
                                         max_strain_rate_per_s=20.0, stress_tolerance=1e-2, hold_steps=5))
    sim.run(400000)
    H0, V0 = sim.cell_H_m.copy(), sim.volume_m3
    path = ee.strain_path(frequency_hz=200.0, ramp_cycles=0.0, pure_shear=0.004, gzx=0.004,
                          phases_rad={"gzx": math.pi / 2})
    sim.set_strain_path(path)
    t_start = sim.time_s
    n_per_cycle = int(round(1.0 / (200.0 * sim.dt_s)))
    for _ in range(4):
        sim.run(n_per_cycle // 4)
        inner = sim.region_stress((0.25,) * 3, (0.75,) * 3)
        assert np.isfinite(sim.boundary_stress_Pa()).all() and np.isfinite(inner["stress_Pa"]).all()
        assert inner["n_particles"] > 0
    F = sim.cell_H_m @ np.linalg.inv(H0)
    tau = sim.time_s - t_start

    def F_path(t):  # the path's F(t), written out here; the cell follows F(t) F(0)^-1 from its start
        a = 0.004 * math.sin(2 * math.pi * 200.0 * t)
        return np.array([[math.exp(a), 0, 0.004 * math.cos(2 * math.pi * 200.0 * t)], [0, 1, 0], [0, 0, math.exp(-a)]])
    assert np.abs(F - F_path(tau) @ np.linalg.inv(F_path(0.0))).max() < 1e-12
    assert abs(sim.volume_m3 / V0 - 1) < 1e-12


# ---------------------------------------------------------------- cylinders -------------------
def test_cylinder_holds_a_column_and_releases_it_when_lifted():
    """56 spheres (r = 0.5 mm) dropped into a cylinder (R = 1.9 mm) on a base plate stay inside it
    (rho + r <= R + 5 % of r) and press on it; lifted at 0.5 m/s past its contents, it carries no
    contact and the heap spreads beyond R."""
    r, R, c = 5e-4, 1.9e-3, np.array([0.02, 0.02, 0.0])
    x = []
    for layer in range(8):
        z = 0.6e-3 + 1.1e-3 * layer
        x.append(c + (0, 0, z))
        for k in range(6):
            ang = math.pi / 3 * k + (math.pi / 6 if layer % 2 else 0.0)
            x.append(c + (1.3e-3 * math.cos(ang), 1.3e-3 * math.sin(ang), z))
    x = np.array(x)
    walls = [ee.plane_wall((0, 0, 0), (0, 0, 1), young_Pa=1e8, mu=0.5, mu_rolling=0.3),
             ee.cylinder_wall(c, (0, 0, 1), R, length_m=0.02, young_Pa=1e8, mu=0.3)]
    sim = ee.simulation(x, np.full(len(x), r), np.eye(3) * 0.04, material=mat(), periodic=(False, False, False),
                        walls=walls, options=ee.options(gravity_m_per_s2=(0, 0, -G)))
    sim.run(60000)
    rho = np.hypot(*(sim.positions_m[:, :2] - c[:2]).T)
    assert (rho + r <= R + 0.05 * r).all()
    assert sim.walls()[1]["normal_force_N"] > 0
    sim.set_wall_velocity(1, (0, 0, 0.5))
    sim.run(120000)
    assert sim.wall_points_m()[1][2] > 0.015
    assert sim.walls()[1]["normal_force_N"] == 0.0
    rho = np.hypot(*(sim.positions_m[:, :2] - c[:2]).T)
    assert rho.max() > R


@pytest.mark.parametrize("where", ["inner face", "outer face", "below the rim", "above the top rim"])
def test_a_cylinder_is_a_thin_tube_with_rims(where):
    """One sphere (r = 0.2 mm) pressed by 4 % of d into the cylinder's inner face, its outer face,
    the lower rim's edge from below (centre on the tube's radius) and the upper rim's edge from
    above: the normal force is k_n delta (k_n = series(E d, E_wall d), delta = 0.08 r) within 1e-6,
    along the surface's normal (radial inward, radial outward, along -axis, along +axis)."""
    r, R, L = 2e-4, 2e-3, 4e-3
    c = np.array([5e-3, 5e-3, 1e-3])
    gap = 0.92 * r
    x, n = {"inner face": (c + (R - gap, 0, L / 2), (-1, 0, 0)), "outer face": (c + (R + gap, 0, L / 2), (1, 0, 0)),
            "below the rim": (c + (R, 0, -gap), (0, 0, -1)), "above the top rim": (c + (R, 0, L + gap), (0, 0, 1))}[where]
    E, Ew = 1e8, 1e9
    sim = ee.simulation([x], [r], np.eye(3) * 1e-2, material=mat(young_Pa=E), periodic=(False,) * 3, dt_s=1e-10,
                        walls=[ee.cylinder_wall(tuple(c), (0, 0, 1), R, length_m=L, young_Pa=Ew)])
    sim.step()
    wc = sim.wall_contacts()
    k = (E * 2 * r) * (Ew * 2 * r) / (E * 2 * r + Ew * 2 * r)
    assert len(wc["normal_force_N"]) == 1
    assert abs(wc["normal_force_N"][0] / (k * 0.08 * r) - 1) < 1e-6
    f = np.asarray(wc["force_on_particle_N"][0])
    assert np.abs(f / np.linalg.norm(f) - np.asarray(n, dtype=float)).max() < 1e-6


def test_the_rim_edge_meets_the_inner_face_continuously():
    """A sphere straddling the inner face (centre 0.9 r inside the radius) just below and just above
    the lower rim (axial -1e-9 m, +1e-9 m): the two normal forces agree within 1e-4 (the rim edge
    and the face meet without a jump; before, the rim was no surface and the face appeared at the
    full depth as the centre passed the rim)."""
    r, R = 2e-4, 2e-3
    c = np.array([5e-3, 5e-3, 1e-3])
    forces = []
    for axial in (-1e-9, 1e-9):
        sim = ee.simulation([c + (R - 0.9 * r, 0, axial)], [r], np.eye(3) * 1e-2, material=mat(), dt_s=1e-10,
                            periodic=(False,) * 3, walls=[ee.cylinder_wall(tuple(c), (0, 0, 1), R, length_m=4e-3,
                                                                            young_Pa=1e9)])
        sim.step()
        forces.append(sim.wall_contacts()["normal_force_N"][0])
    assert abs(forces[0] / forces[1] - 1) < 1e-4


# ---------------------------------------------------------------- controllers -----------------
def _column(top_gap=1.0e-3, periodic=(True, True, False)):
    x, rad = grid_cloud((4, 4, 4), 1.1e-3, 5e-4, jitter=0.05)
    L = 4 * 1.1e-3
    walls = [ee.wall(0.0, +1, young_Pa=1e9), ee.wall(4 * 1.1e-3 + top_gap, -1, young_Pa=1e9)]
    return ee.simulation(x, rad, np.diag([L, L, 8e-3]), material=mat(young_Pa=1e9), periodic=periodic,
                         walls=walls, options=ee.options(local_damping=0.2))


@pytest.fixture(scope="module")
def column_state():
    """An x-y periodic column of 64 spheres pressed by its top wall's servo to 50 kPa (capped at
    0.05 m/s); the exact state after the servo's stop, and the stop reason."""
    sim = _column()
    sim.set_wall_servo(1, 5e4, max_speed_m_per_s=0.05, stress_tolerance=5e-3, hold_steps=20)
    steps, stop = sim.run(1_500_000)
    return sim.get_state(), stop


def _column_from(state):
    sim = _column()
    sim.set_state(state)  # walls, their controllers and contact history come back with it
    return sim


def test_wall_servo_reaches_its_normal_stress_and_stops(column_state):
    """The top wall's servo brings F_n/A to 50 kPa within its 0.5 % tolerance and stops with
    servo_converged; the Love-Weber sigma_zz agrees within 3 %."""
    state, stop = column_state
    assert stop == "servo_converged"
    sim = _column_from(state)
    top = sim.wall_stresses()[1]
    assert top["normal_stress_Pa"] == pytest.approx(5e4, rel=5e-3)
    assert top["area_m2"] == pytest.approx((4 * 1.1e-3) ** 2, rel=1e-12)
    assert sim.stress_Pa()[2, 2] == pytest.approx(5e4, rel=0.03)


def test_program_and_hold_give_exact_positions_and_constant_volume(column_state):
    """With a no-slip bottom wall following u(t) = A sin(2 pi f t) along x, the bottom's position is
    exact (to 1e-15 m: set, not summed), the held top wall does not move, so the gap and the volume
    between the walls stay constant while the bottom shears the specimen (constant-volume simple
    shear by walls) and drags it along x."""
    sim = _column_from(column_state[0])
    sim.hold_wall(1)
    sim.set_wall_law(0, 1e9, 0.5, 0.3, True, True)
    p0, top0, V0 = np.array(sim.wall_points_m()[0]), np.array(sim.wall_points_m()[1]), sim.volume_m3
    t0 = sim.time_s
    sim.set_wall_program(0, (1, 0, 0), amplitude_m=2e-4, frequency_hz=50.0)
    for _ in range(5):
        sim.run(3000)
        u = 2e-4 * math.sin(2 * math.pi * 50.0 * (sim.time_s - t0))
        p = np.array(sim.wall_points_m()[0])
        assert abs(p[0] - p0[0] - u) < 1e-15 and p[1] == p0[1] and p[2] == p0[2]
        assert np.array_equal(np.array(sim.wall_points_m()[1]), top0)
        assert sim.volume_m3 == V0
    assert abs(sim.wall_forces_N()[0][0]) > 0


def test_gravity_is_off_unless_set_and_a_free_fall_is_exact():
    """No gravity by default (a free sphere stays put); with g set, a free sphere falls
    z = z0 - g t^2/2 (the leapfrog is exact for a constant force, to 1e-12 m)."""
    sim = ee.simulation([[0.01, 0.01, 0.01]], [1e-3], np.eye(3) * 0.02, material=mat(), periodic=(False,) * 3)
    sim.run(1000)
    assert sim.positions_m[0, 2] == 0.01
    sim.set_gravity((0.0, 0.0, -G))
    n = 1000
    sim.run(n)
    t = n * sim.dt_s
    # leapfrog: v_{1/2} = -g dt, x_n = x0 - g dt^2 n (n + 1) / 2
    assert sim.positions_m[0, 2] == pytest.approx(0.01 - G * sim.dt_s ** 2 * n * (n + 1) / 2, abs=1e-12)
    assert abs(sim.positions_m[0, 2] - (0.01 - 0.5 * G * t * t)) < G * sim.dt_s * t  # O(dt) from the half step


def test_region_stress_adds_up_to_the_whole(column_state):
    """Love-Weber stress of regions: the layer from the floor to the top wall holds every particle
    and the volume between the walls, so it equals stress_Pa (to 1e-9 relative: the region takes
    the arms from the positions now, stress_Pa from those of the force evaluation, one step
    earlier); two layers that split it add up volume-weighted to the whole (1e-12)."""
    sim = _column_from(column_state[0])
    h_cell = sim.cell_H_m[2, 2]
    top = sim.wall_positions_m()[1] / h_cell
    whole = sim.region_stress((0, 0, 0), (1, 1, top))
    assert whole["n_particles"] == sim.n_particles
    assert whole["volume_m3"] == pytest.approx(sim.volume_m3, rel=1e-12)
    scale = np.abs(sim.stress_Pa()).max()
    assert np.abs(whole["stress_Pa"] - sim.stress_Pa()).max() < 1e-9 * scale
    for cut in (0.13, 0.27, 0.33):
        a, b = sim.region_stress((0, 0, 0), (1, 1, cut)), sim.region_stress((0, 0, cut), (1, 1, top))
        mix = (a["stress_Pa"] * a["volume_m3"] + b["stress_Pa"] * b["volume_m3"]) / whole["volume_m3"]
        assert np.abs(mix - whole["stress_Pa"]).max() < 1e-12 * scale


# ---------------------------------------------------------------- bad input -------------------
def test_a_wall_cutting_through_particles_is_refused():
    x = np.array([[0.005, 0.005, 0.0009]])
    with pytest.raises(ValueError, match=r"positions_m\[0\]: walls\[0\] cuts through the particle .*allowed at the start"):
        ee.simulation(x, [1e-3], np.eye(3) * 0.01, periodic=(True, True, False), walls=[ee.wall(0.0, +1)])


def test_a_servo_target_of_the_wrong_sign_is_refused():
    sim = _column()
    with pytest.raises(ValueError, match=r"target_Pa = -50000.* out of range: \(0, inf\)"):
        sim.set_wall_servo(1, -5e4)
    with pytest.raises(ValueError, match=r"target_Pa = -50000.* out of range: \(0, inf\)"):
        ee.stress_servo(-5e4)


def test_a_box_smaller_than_three_cutoffs_is_refused():
    x, rad = grid_cloud((2, 2, 2), 4.6e-4, 2e-4)
    with pytest.raises(ValueError, match=r"box width along axis 0 .* below 3 cut-offs .*allowed: \["):
        ee.simulation(x, rad, np.eye(3) * 2 * 4.6e-4, periodic=(False,) * 3, walls=ee.box_walls())


def test_a_cylinder_smaller_than_the_largest_particle_is_refused():
    with pytest.raises(ValueError, match=r"walls\[0\]\.radius_m = 0\.0008.* out of range: \(0\.001"):
        ee.simulation([[0.01, 0.01, 0.01]], [1e-3], np.eye(3) * 0.02, periodic=(False,) * 3,
                      walls=[ee.cylinder_wall((0.01, 0.01, 0.0), (0, 0, 1), 8e-4)])


def test_a_plane_wall_across_a_periodic_axis_is_refused():
    with pytest.raises(ValueError, match=r"walls\[0\]\.normal: not perpendicular to the periodic cell vector 0"):
        ee.simulation([[0.005, 0.005, 0.005]], [1e-3], np.eye(3) * 0.01, periodic=(True, True, False),
                      walls=[ee.plane_wall((0.0, 0, 0), (1, 0, 1))])


@pytest.mark.parametrize("skins_per_step, warns", [(2.0, True), (0.01, False)])
def test_walls_that_force_a_rebuild_every_step_say_so_once(skins_per_step, warns):
    """A wall that moves by the neighbour skin every step makes the engine rebuild its lists on
    every step; the run says so in one RuntimeWarning, once, naming the skin; a slow wall does not.
    Two spheres at rest between two plane walls, the top one withdrawing (nothing touches it)."""
    import warnings
    x = [[0.005, 0.005, 0.004], [0.005, 0.005, 0.006]]
    skin_m = 0.1 * 2 * 1e-3   # skin_fraction x 2 r_max

    def scene(speed_m_s):
        top = ee.plane_wall((0.0, 0.0, 0.02), (0, 0, -1), velocity_m_per_s=(0.0, 0.0, speed_m_s))
        return ee.simulation(x, [1e-3, 1e-3], np.diag([0.01, 0.01, 0.03]), periodic=(True, True, False),
                             walls=[ee.plane_wall((0.0, 0.0, 0.0), (0, 0, 1)), top],
                             options=ee.options(skin_fraction=0.1))
    sim = scene(skins_per_step * skin_m / scene(0.0).dt_s)   # the wall moves skins_per_step skins a step
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        sim.run(50)
        sim.run(50)
    msgs = [str(w.message) for w in got if issubclass(w.category, RuntimeWarning) and "rebuilt" in str(w.message)]
    assert len(msgs) == (1 if warns else 0), msgs
    if warns:
        assert "neighbour skin (0.0002 m)" in msgs[0] and "skin_fraction" in msgs[0]
