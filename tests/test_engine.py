"""engine_ext physics tests (issue 2). Each test states the fact and the tolerance it asserts."""
import math
import re
import shutil
import subprocess
import textwrap
from pathlib import Path

import numpy as np
import pytest

import engine_ext as ee

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / "build" / "test_cache"


# ---------------------------------------------------------------- collisions ---------
def collide(eps, N, wall=False, rolling=True, r=1e-3, v0=0.1, young=1e8, phase=0.5):
    """Head-on collision (pair, or sphere on a wall); returns the measured restitution.

    phase in [0, 1): when, within a step, the contact begins. The dashpot force jumps to
    c_n v at contact; the engine weights the first impulse by the true contact time
    (contact_start_weight), without which the error would be first order in dt and depend on
    the phase."""
    mat = ee.material(young_Pa=young, density_kg_m3=2650, restitution=eps, mu=0.5, mu_rolling=0.3)
    opt = ee.options(rolling=rolling)
    L = 0.02
    dt = ee.simulation(np.array([[0.5 * L] * 3]), [r], np.eye(3) * L, material=mat, steps_per_cycle_N=N).dt_s
    gap = (3 + phase) * dt * (v0 if wall else 2 * v0)  # contact begins at step 3 + phase
    if wall:
        x = np.array([[0.5 * L, 0.5 * L, r + gap]])
        sim = ee.simulation(x, [r], np.eye(3) * L, material=mat, options=opt, periodic=(True, True, False),
                            walls=[ee.wall(0.0, +1, young_Pa=young)], steps_per_cycle_N=N)
        sim.velocities_m_per_s = np.array([[0, 0, -v0]])
        approach = v0
    else:
        x = np.array([[0.5 * L - r - gap / 2, 0.5 * L, 0.5 * L], [0.5 * L + r + gap / 2, 0.5 * L, 0.5 * L]])
        sim = ee.simulation(x, [r, r], np.eye(3) * L, material=mat, options=opt, steps_per_cycle_N=N)
        sim.velocities_m_per_s = np.array([[v0, 0, 0], [-v0, 0, 0]])
        approach = 2 * v0
    touched = False
    for _ in range(200000):
        sim.step()
        c = sim.contact_stats()["n_contacts"] if not wall else int(np.abs(sim.wall_forces_N()[0]).sum() > 0)
        touched |= c > 0
        if touched and c == 0:
            v = sim.velocities_m_per_s
            return (v[0, 2] if wall else v[1, 0] - v[0, 0]) / approach
    raise AssertionError("collision did not end")


EPS = [0.05, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99]


@pytest.mark.parametrize("wall", [False, True])
def test_restitution_within_1p5_percent_at_N100(wall):
    """Head-on restitution matches Eq. 3.12 within 1.5 % at N = 100, particle-particle and -wall,
    for contacts that begin early, mid and late in a step."""
    for eps in EPS:
        for phase in (0.05, 0.5, 0.95):
            measured = collide(eps, 100, wall=wall, phase=phase)
            assert abs(measured - eps) / eps < 0.015, (eps, phase, measured)


def test_restitution_converges_with_observed_order():
    """The restitution error falls steadily with N, at an observed order >= 1.8 for contacts that
    begin mid-step or at the worst phase (second-order overlap-rate extrapolation and start-phase
    weighting). The error at the thesis's N = 15 is measured and printed, and stays below 2 %."""
    Ns = [15, 30, 60, 120]
    phases = np.linspace(0.05, 0.95, 7)
    for eps in (0.1, 0.3, 0.7):
        mid = [abs(collide(eps, N, phase=0.5) - eps) / eps for N in Ns]
        avg = [abs(np.mean([collide(eps, N, phase=ph) for ph in phases]) - eps) / eps for N in Ns]
        worst = [max(abs(collide(eps, N, phase=ph) - eps) / eps for ph in (0.0, 0.999)) for N in Ns]
        for err in (mid, worst):
            assert all(a > b for a, b in zip(err, err[1:])), (eps, err)
        order_mid = -np.polyfit(np.log(Ns), np.log(mid), 1)[0]
        order_worst = -np.polyfit(np.log(Ns), np.log(worst), 1)[0]
        assert order_mid >= 1.8 and order_worst >= 1.8, (eps, order_mid, order_worst)
        assert max(mid[0], worst[0]) < 0.02
        assert avg[-1] < 0.002
        print(f"eps = {eps}: N = 15 error mid-step {mid[0]*100:.2f} %, phase-averaged {avg[0]*100:.2f} %, "
              f"worst phase {worst[0]*100:.2f} %; orders {order_mid:.2f} (mid), {order_worst:.2f} (worst)")


def test_energy_of_collision_is_kinetic_plus_dissipated():
    """In a free pair collision, initial kinetic energy = final kinetic + dissipated, to 1e-5."""
    mat = ee.material(young_Pa=1e8, restitution=0.3, mu=0.5, mu_rolling=0.3)
    L, r = 0.02, 1e-3
    x = np.array([[0.5 * L - 1.05 * r, 0.5 * L, 0.5 * L], [0.5 * L + 1.05 * r, 0.5 * L + 0.5 * r, 0.5 * L]])
    sim = ee.simulation(x, [r, r], np.eye(3) * L, material=mat, options=ee.options(energy=True))
    sim.velocities_m_per_s = np.array([[0.1, 0, 0], [-0.1, 0, 0]])  # oblique: slides and rolls
    e0 = sim.energy()["kinetic_J"]
    sim.run(20000)
    e = sim.energy()
    total = e["kinetic_J"] + e["elastic_J"] + e["dissipated_normal_J"] + e["dissipated_sliding_J"] + e["dissipated_rolling_J"]
    assert e["elastic_J"] == 0.0
    assert abs(total - e0) / e0 < 1e-5  # measured 1.5e-6: trapezoidal work vs leapfrog, O(dt^2)


# ---------------------------------------------------------------- law slots ----------
def test_coulomb_threshold_static_and_dynamic():
    """Sticking below mu_s Fn; sliding above it is capped at mu_d Fn; sliding stops below mu_d Fn."""
    kt, fn = 1e4, 10.0
    f, sliding, _ = ee.tangential_force([0, 0, 0], [4.99e-4, 0, 0], kt, 0.5, 0.4, fn, False)
    assert not sliding and abs(f[0] + 4.99) < 1e-12
    f, sliding, _ = ee.tangential_force([0, 0, 0], [5.01e-4, 0, 0], kt, 0.5, 0.4, fn, False)
    assert sliding and abs(np.linalg.norm(f) - 4.0) < 1e-12
    f, sliding, _ = ee.tangential_force([-4.0, 0, 0], [-1e-5, 0, 0], kt, 0.5, 0.4, fn, True)
    assert not sliding and abs(f[0] + 3.9) < 1e-12


def test_rolling_moment_saturates_with_elastic_slope():
    """M_r grows with slope k_r = R_r^2 k_t, then stays at mu_r R_r F_n."""
    Rr, kt, mu_r, fn = 0.5e-3, 1e5, 0.3, 2.0
    kr, limit = Rr**2 * kt, mu_r * Rr * fn
    m = np.zeros(3)
    for k in range(1, 200):
        m, at_limit, _ = ee.rolling_moment(m, [0, 0.7e-3, 0], kr, limit)
        expected = min(kr * 0.7e-3 * k, limit)
        assert abs(np.linalg.norm(m) - expected) < 1e-12 * max(expected, 1e-12)
        assert at_limit == (kr * 0.7e-3 * k > limit)


def test_history_invariant_under_rigid_rotation():
    """A stored force carried through one full rigid turn keeps its magnitude (1e-12) and returns
    to its start (1e-5) with the frame."""
    from scipy.spatial.transform import Rotation
    axis = np.array([0.2, 0.9, -0.4]); axis /= np.linalg.norm(axis)
    n = np.array([0.3, -0.1, 1.0]); n /= np.linalg.norm(n)
    f0 = np.cross(n, [1.0, 0, 0]); f0 *= 2.5 / np.linalg.norm(f0)
    R = Rotation.from_rotvec(axis * 2 * np.pi / 3000).as_matrix()
    f, nn = f0.copy(), n.copy()
    for _ in range(3000):
        n_new = R @ nn
        f = ee.carry_into_frame(f, nn, n_new, (2 * np.pi / 3000) * axis @ (0.5 * (nn + n_new)))
        nn = n_new
    assert abs(np.linalg.norm(f) - 2.5) < 1e-12
    assert np.linalg.norm(f - f0) / 2.5 < 1e-5


# ---------------------------------------------------------------- cell and pairs -----
def test_pair_across_sheared_periodic_boundary_behaves_as_interior():
    """The same collision across the boundary of a tilted cell and inside it gives the same
    restitution (to 1e-8) and the same peak force (1e-8 relative)."""
    def run(across):
        L, r = 0.02, 1e-3
        H = np.eye(3) * L
        H[0, 1] = 0.3 * L  # tilted cell
        y = 0.5 * L
        xa = [L + 0.3 * y - 1.05 * r if across else 0.5 * L - 1.05 * r, y, 0.5 * L]
        xb = [0.3 * y + 1.05 * r if across else 0.5 * L + 1.05 * r, y, 0.5 * L]
        mat = ee.material(young_Pa=1e8, restitution=0.5, mu=0.5, mu_rolling=0.3)
        sim = ee.simulation(np.array([xa, xb]), [r, r], H, material=mat)
        sim.velocities_m_per_s = np.array([[0.1, 0.02, 0], [-0.1, 0, 0]])
        peak = 0.0
        for _ in range(3000):
            sim.step()
            c = sim.contacts()
            if len(c["normal_force_N"]):
                peak = max(peak, c["normal_force_N"][0])
        v = sim.velocities_m_per_s
        return v[1] - v[0], peak
    (va, pa), (vb, pb) = run(True), run(False)
    assert pa > 0 and abs(pa - pb) / pa < 1e-8
    assert np.allclose(va, vb, rtol=0, atol=1e-9)


def test_volume_constant_over_a_million_steps_of_cyclic_cv_shear():
    """det H stays constant to 1e-12 relative over 10^6 steps of a Rayleigh-type CV path
    (pure shear + shear, ramped), with particles in the cell."""
    rng = np.random.default_rng(0)
    L, r = 0.01, 0.4e-3
    x = rng.random((8, 3)) * L
    sim = ee.simulation(x, [r] * 8, np.eye(3) * L, material=ee.material(young_Pa=1e8), dt_s=1e-6)
    sim.set_strain_path(ee.strain_path(frequency_hz=20.0, ramp_cycles=2, pure_shear=0.01, gzx=0.01,
                                       phases_rad={"gzx": np.pi / 2}))
    V0 = sim.volume_m3
    sim.run(1_000_000)
    assert sim.step_count == 1_000_000
    assert abs(sim.volume_m3 / V0 - 1) < 1e-12
    assert np.isfinite(sim.cell_H_m).all()


def test_cell_follows_prescribed_deformation_gradient():
    """H(t) = F(t) H0 to 1e-12 over a ramped Love path (gxy and gyz a quarter period apart)."""
    L = 0.01
    sim = ee.simulation(np.array([[0.005, 0.005, 0.005]]), [0.4e-3], np.eye(3) * L,
                        material=ee.material(young_Pa=1e8), dt_s=2e-6)
    path = ee.strain_path(frequency_hz=5.0, ramp_cycles=1, gxy=0.006, gyz=0.006, phases_rad={"gyz": np.pi / 2},
                          start_time_s=0.0)
    sim.set_strain_path(path)
    H0 = sim.cell_H_m.copy()
    for _ in range(10):
        sim.run(10000)
        t = sim.time_s
        F = path.deformation_gradient(t)
        assert np.abs(sim.cell_H_m - F @ H0).max() / L < 1e-12


# ---------------------------------------------------------------- bad input ----------
@pytest.mark.parametrize("kwargs, name", [
    (dict(radii=[-1e-3]), "radii_m"),
    (dict(eps=0.0), "restitution"),
    (dict(eps=1.2), "restitution"),
    (dict(N=4.0), "steps_per_cycle_N"),
    (dict(threads=0), "threads"),
])
def test_bad_input_names_the_parameter(kwargs, name):
    radii = kwargs.get("radii", [1e-3])
    with pytest.raises(ValueError, match=name):
        mat = ee.Material()
        mat.restitution = kwargs.get("eps", 0.3)
        opt = ee.Options()
        opt.threads = kwargs.get("threads", 1)
        ee.simulation(np.array([[0.005, 0.005, 0.005]]), radii, np.eye(3) * 0.01, material=mat, options=opt,
                      steps_per_cycle_N=kwargs.get("N", 15.0))


def test_overlapping_walls_are_refused():
    with pytest.raises(ValueError, match="walls: gap"):
        ee.simulation(np.array([[0.005, 0.005, 0.0012]]), [1e-3], np.eye(3) * 0.01, periodic=(True, True, False),
                      walls=[ee.wall(0.001, +1), ee.wall(0.0015, -1)])


def test_unknown_keyword_is_refused():
    with pytest.raises(ValueError, match="unknown parameter 'youngs'"):
        ee.material(youngs=1e9)


def test_unstable_run_stops_and_names_step_and_particles():
    """A timestep far above Eq. 3.23 makes the run stop with InstabilityError naming the step."""
    L, r = 0.02, 1e-3
    x = np.array([[0.5 * L - 1.01 * r, 0.5 * L, 0.5 * L], [0.5 * L + 1.01 * r, 0.5 * L, 0.5 * L]])
    sim = ee.simulation(x, [r, r], np.eye(3) * L, material=ee.material(young_Pa=1e8, restitution=0.99))
    sim.dt_s = sim.dt_s * 40
    sim.velocities_m_per_s = np.array([[2.0, 0, 0], [-2.0, 0, 0]])
    with pytest.raises(ee.InstabilityError, match=r"unstable at step \d+ .*particles 0 and 1"):
        sim.run(1000)


# ---------------------------------------------------------------- dense specimen ------
@pytest.fixture(scope="session")
def dense500():
    """A 500-sphere K0 specimen (d = 1.8 mm, E = 1e9, sigma_z = 100 kPa), cached in build/."""
    path = CACHE / "dense500.npz"
    if not path.exists():
        from studies.specimen.prepare import make_specimen
        CACHE.mkdir(parents=True, exist_ok=True)
        sim, _ = make_specimen(n=500, seed=1, quiet=True)
        np.savez(path, positions_m=sim.positions_m, radii_m=np.asarray(sim.radii_m), cell_H_m=sim.cell_H_m)
    return dict(np.load(path))


def _sim(p, **opt):
    mat = ee.material(young_Pa=1e9, mu=0.5, mu_rolling=0.3, restitution=0.3)
    return ee.simulation(p["positions_m"], p["radii_m"], p["cell_H_m"], material=mat, options=ee.options(**opt))


def test_energy_balance_closes_within_half_percent(dense500):
    """Over a 500-sphere CV cyclic-shear run, kinetic + elastic + dissipated - boundary work stays
    constant within 0.5 % of the boundary work; the boundary work equals V * int sigma:d eps (1e-4)."""
    sim = _sim(dense500, energy=True)
    sim.set_strain_path(ee.strain_path(frequency_hz=50.0, ramp_cycles=0.0, gxy=0.01))

    def total(e):
        return (e["kinetic_J"] + e["elastic_J"] + e["dissipated_normal_J"] + e["dissipated_sliding_J"]
                + e["dissipated_rolling_J"] - e["boundary_work_J"])
    t0 = total(sim.energy())
    sim.run(30000)
    e = sim.energy()
    assert e["dissipated_sliding_J"] > 0 and e["dissipated_normal_J"] > 0
    assert abs(total(e) - t0) < 0.005 * abs(e["boundary_work_J"])
    wv = sim.accumulators()["work_per_volume_Pa"] * sim.volume_m3
    assert abs(wv - e["boundary_work_J"]) < 1e-4 * abs(e["boundary_work_J"])


def test_parallel_regions_really_get_two_threads():
    """The thread-count test below compares 1 and 2 threads; it means something only if a
    parallel region of the module gets its 2 threads (a build without OpenMP gets 1)."""
    assert ee._core.openmp_team_size(1) == 1
    assert ee._core.openmp_team_size(2) == 2
    with pytest.raises(ValueError, match="threads"):
        ee._core.openmp_team_size(0)


def _touching(sim):
    c = sim.contacts()
    return set(zip(np.asarray(c["i"]).tolist(), np.asarray(c["j"]).tolist()))


@pytest.mark.skipif(len(ee._core.kernel_isas) < 2, reason="this CPU runs no lane kernel (no AVX2): one path only")
def test_lane_pair_loops_are_bitwise_the_one_contact_loop(dense500):
    """The lane pair loops (AVX2: four contacts per lane group; AVX-512: eight, where the CPU has
    them) give bitwise the same positions, spins, forces, contact states and stress as the
    one-contact loop (sse2) after 2000 steps of CV shear at 5 % strain, with rolling and twisting
    on, rolling off and twisting off. The runs slide (> 10 % of the contacts) and reach the
    rolling limit (> 10 %), so both capped branches are exercised. With the energy bookkeeping
    on, the energy totals too are the same to the bit: each contact's terms, the closing terms of
    contacts that open included (the test checks that some of the first step's open), are summed in
    pair order."""
    for kw in ({}, dict(rolling=False), dict(twisting=False), dict(energy=True)):
        runs = {}
        for isa in ee._core.kernel_isas:
            sim = _sim(dense500, kernel_isa=isa, **kw)
            sim.set_strain_path(ee.strain_path(frequency_hz=50.0, ramp_cycles=0.0, gxy=0.05))
            sim.run(1)
            touching0 = _touching(sim)
            sim.run(2000)
            assert touching0 - _touching(sim), "no contact opened: the closing terms untested"
            st = sim.contact_stats()
            assert st["sliding_fraction"] > 0.1
            if kw.get("rolling", True):
                assert st["rolling_limit_fraction"] > 0.1
            c = sim.contacts()
            runs[isa] = [sim.positions_m, sim.get_state()["spins_rad_per_s"], sim.forces_N, sim.stress_Pa(),
                         c["tangential_force_on_i_N"], c["rolling_moment_on_i_Nm"], c["sliding"]]
            if kw.get("energy"):
                e = sim.energy()
                assert e["dissipated_normal_J"] > 0 and e["dissipated_sliding_J"] > 0 and e["boundary_work_J"] != 0
                runs[isa].append([e[k] for k in sorted(e)])
        for isa in ee._core.kernel_isas[1:]:
            for a, b in zip(runs["sse2"], runs[isa]):
                np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=f"{isa} against sse2, {kw}")


def test_lane_kernels_are_compiled_inside_their_target_functions():
    """Every function that takes or returns lane vectors (double __vector(4) or (8)) is inlined
    into chunk_avx2 / chunk_avx512, and so compiled for their instruction set: an out-of-line
    copy is compiled for generic x86-64 and runs its vectors in SSE2 halves. GCC once left
    evaluate_batch out of line for rolling off (the pair loop 1.7x slower, motion unchanged, so
    no bitwise test could see it). Checked in the built module's symbol table (nm, binutils)."""
    so = Path(ee._core.__file__)
    out = subprocess.run(["nm", "-C", str(so)], capture_output=True, text=True, check=True).stdout
    assert "chunk_avx2" in out or len(ee._core.kernel_isas) < 2, "the module holds no lane loop (stripped?)"
    lane = [ln for ln in out.splitlines() if "__vector(" in ln and re.match(r"^[0-9a-f]+ [tTwW] ", ln)]
    assert not lane, "lane-vector functions outside the target loops:\n" + "\n".join(ln[:160] for ln in lane)


def test_kernel_isa_is_checked():
    """An unknown kernel_isa, or one this CPU lacks, is refused with one line naming it; auto is
    the fastest the CPU runs."""
    p = dict(positions_m=np.zeros((1, 3)), radii_m=np.array([1e-3]), cell_H_m=np.eye(3) * 0.01)
    with pytest.raises(ValueError, match="kernel_isa = 'neon' is out of range: one of auto, sse2, avx2, avx512"):
        _sim(p, kernel_isa="neon")
    sim = _sim(p, kernel_isa="sse2")
    for isa in ("avx2", "avx512"):
        if isa not in ee._core.kernel_isas:
            with pytest.raises(ValueError, match=f"kernel_isa = '{isa}': this CPU runs only"):
                _sim(p, kernel_isa=isa)
    assert ee._core.kernel_isa_used("auto") == ee._core.kernel_isas[-1]
    bad = sim.options
    bad.kernel_isa = "fast"
    with pytest.raises(ValueError, match="kernel_isa"):
        sim.options = bad
    assert sim.options.kernel_isa == "sse2"


def test_threads_and_resume_are_bitwise_reproducible(dense500):
    """1 and 2 threads give bitwise-identical states (fixed-order reductions; one thread adds the
    forces in the pair loop, two gather them), and a run resumed from get_state() repeats the
    uninterrupted run bit for bit."""
    def run(threads, split):
        sim = _sim(dense500, threads=threads)
        sim.set_strain_path(ee.strain_path(frequency_hz=20.0, ramp_cycles=0.0, gxy=0.01))
        sim.run(split)
        state = sim.get_state()
        sim2 = _sim(dense500, threads=threads)
        sim2.set_strain_path(ee.strain_path(frequency_hz=20.0, ramp_cycles=0.0, gxy=0.01, start_time_s=0.0))
        sim2.set_state(state)
        sim2.run(3000 - split)
        return sim2.positions_m, sim2.stress_Pa()
    x1, s1 = run(1, 1500)
    x2, s2 = run(2, 700)
    assert np.array_equal(x1, x2) and np.array_equal(s1, s2)


def test_skin_changes_the_pair_list_and_memory_not_the_motion(dense500):
    """Until the next rebuild the skin decides only which pairs within reach but apart the list
    holds: 300 steps of CV shear with no rebuild after the first give bitwise the same positions,
    velocities and forces at skin 0.15 and 0.05, with fewer pairs at 0.05. With one thread in id
    order (forces added in the pair loop) the list holds no per-pair torques or gather lists; two
    threads need them: exactly 48 + 8 B per pair and 4 B per particle (+ 4) more."""
    out = {}
    for skin in (0.15, 0.05):
        for threads in (1, 2):
            sim = _sim(dense500, threads=threads, skin_fraction=skin)
            sim.set_strain_path(ee.strain_path(frequency_hz=20.0, ramp_cycles=0.0, gxy=0.01))
            sim.run(300)
            assert sim.neighbor_rebuilds == 1, "the premise: no rebuild after the first"
            out[skin, threads] = (sim.positions_m, sim.velocities_m_per_s, sim.forces_N, sim.n_pairs, sim.bytes,
                                  sim.n_particles)
    for k in range(3):
        assert np.array_equal(out[0.15, 1][k], out[0.05, 1][k]) and np.array_equal(out[0.15, 1][k], out[0.05, 2][k])
    assert out[0.05, 1][3] < 0.9 * out[0.15, 1][3]
    for skin in (0.15, 0.05):
        m, n = out[skin, 1][3], out[skin, 1][5]
        assert out[skin, 2][4] - out[skin, 1][4] == 56 * m + 4 * (n + 1)


def test_rolling_off_costs_no_rolling_and_changes_the_result(dense500):
    """With rolling off, no contact carries a rolling moment; with it on, some do."""
    on, off = _sim(dense500, rolling=True), _sim(dense500, rolling=False)
    for s in (on, off):
        s.set_strain_path(ee.strain_path(frequency_hz=20.0, ramp_cycles=0.0, gxy=0.01))
        s.run(2000)
    assert np.abs(off.contacts()["rolling_moment_on_i_Nm"]).max() == 0.0
    assert np.abs(on.contacts()["rolling_moment_on_i_Nm"]).max() > 0.0


def test_voronoi_centroid_distances_are_finite_and_small(dense500):
    """Voro++ radical cells of a dense specimen: every cell found, |P - O| < 0.5 d."""
    sim = _sim(dense500)
    d = np.asarray(sim.centroid_distances_m())
    assert np.isfinite(d).all() and d.max() < 0.9e-3


# ---------------------------------------------------------------- YADE bridge --------
@pytest.mark.skipif(shutil.which("yade") is None, reason="yade is not installed")
def test_yade_driver_advances_engine_and_writes_back(tmp_path):
    """Inside YADE, O.run() advances engine_ext; positions and the cell written back match the
    engine state exactly, and O.time equals the engine time."""
    script = tmp_path / "drive.py"
    script.write_text(textwrap.dedent("""
        from yade import pack, utils, O, FrictMat
        import numpy as np
        from engine_ext.yade_bridge import from_yade, Driver
        O.periodic = True
        O.cell.hSize = utils.Matrix3(0.02,0,0, 0,0.02,0, 0,0,0.02)
        O.materials.append(FrictMat(young=1e8, poisson=1.0, frictionAngle=0.46, density=2650))
        sp = pack.SpherePack(); sp.makeCloud((0,0,0), (0.02,0.02,0.02), rMean=0.001, rRelFuzz=0, periodic=True, seed=1)
        sp.toSimulation()
        sim, ids = from_yade(O)
        sim.set_velocity_gradient(np.array([[0,0,0],[0.5,0,0],[0,0,0]]))
        Driver(sim, ids, substeps=50).install(O)
        O.run(20, True)
        x = np.array([list(O.bodies[i].state.pos) for i in ids])
        print("RESULT", np.abs(x - sim.positions_m).max(), abs(O.cell.hSize[1,0] - sim.cell_H_m[1,0]), abs(O.time - sim.time_s) / sim.time_s)
    """))
    out = subprocess.run(["yade", "-n", "-x", str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    line = [l for l in out.stdout.splitlines() if l.startswith("RESULT")]
    assert line, out.stdout[-2000:] + out.stderr[-2000:]
    dx, dh, dt = map(float, line[0].split()[1:])
    assert dx == 0.0 and dh == 0.0 and dt < 1e-12


def test_strong_damping_at_coarse_steps_is_refused():
    """With eta > ~1.2 the explicit dashpot needs more than the thesis's N > 4: the pair-mode
    limit is N > pi/4 undamped (leapfrog omega dt < 2), 4.06 at eps = 0.1, 6.21 at eps = 0.05;
    a run below it is refused naming N and the limit, one above it runs."""
    assert abs(ee.min_stable_steps_per_cycle(0.0) - math.pi / 4) < 1e-9
    assert abs(ee.min_stable_steps_per_cycle(ee.damping_ratio_from_restitution(0.05)) - 6.21) < 0.01
    x = np.array([[0.005, 0.005, 0.005]])
    mat = ee.material(restitution=0.05)
    with pytest.raises(ValueError, match=r"steps_per_cycle_N = 5.0.* needs N > 6.2"):
        ee.simulation(x, [1e-3], np.eye(3) * 0.01, material=mat, steps_per_cycle_N=5.0)
    ee.simulation(x, [1e-3], np.eye(3) * 0.01, material=mat, steps_per_cycle_N=6.5)


def test_phase_times_add_up_to_no_more_than_the_run(dense500):
    """phase_times_s: every phase >= 0, the pair phase > 0, and their sum no more than the wall
    time of the run that produced them (they are laps of one steady clock)."""
    import time
    sim = _sim(dense500)
    sim.set_strain_path(ee.strain_path(frequency_hz=20.0, ramp_cycles=0.0, gxy=0.01))
    t0 = time.perf_counter()
    sim.run(500)
    wall = time.perf_counter() - t0
    t = sim.phase_times_s()
    assert set(t) == {"pairs", "gather", "walls", "control", "integrate", "rebuild"}
    assert all(v >= 0.0 for v in t.values()) and t["pairs"] > 0.0 and t["walls"] == 0.0
    assert sum(t.values()) <= wall


def test_threads_beyond_the_cores_are_accepted_with_one_warning():
    """More threads than cores: accepted (same motion), one warning per count, none within the cores."""
    import os
    import warnings
    cores = len(os.sched_getaffinity(0))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        o = ee.options(threads=cores + 3)
        ee.options(threads=cores + 3)
        ee.options(threads=1)
    assert o.threads == cores + 3
    msgs = [str(x.message) for x in w if "exceeds" in str(x.message)]
    assert len(msgs) == 1 and f"threads = {cores + 3}" in msgs[0] and "accepted" in msgs[0]


def test_the_engine_mixing_and_time_step_bound_to_python_are_the_equations_and_the_simulations():
    """ee._core.mix_pair / mix_wall give Eq. 3.7-3.11 (k_n = E d_i E d_j / (E d_i + E d_j), wall
    E_b d, c_n = 2 eta sqrt(m* k_n), k_t = r_k k_n), derived here independently; critical_timestep
    gives the dt a simulation of those radii and walls takes (Eq. 3.23), to the bit."""
    mat = ee.material(young_Pa=2e8, density_kg_m3=2650.0, restitution=0.4, stiffness_ratio=0.8, mu=0.5,
                      mu_rolling=0.3)
    ri, rj = 0.8e-3, 1.1e-3
    mi, mj = (2650.0 * 4.0 / 3.0 * math.pi * r ** 3 for r in (ri, rj))
    eta = ee.damping_ratio_from_restitution(0.4)
    c = ee._core.mix_pair(mat, ri, mi, rj, mj)
    kn = (2e8 * 2 * ri) * (2e8 * 2 * rj) / (2e8 * 2 * ri + 2e8 * 2 * rj)
    assert c["kn_N_per_m"] == pytest.approx(kn, rel=1e-15)
    assert c["kt_N_per_m"] == pytest.approx(0.8 * kn, rel=1e-15)
    assert c["cn_N_s_per_m"] == pytest.approx(2 * eta * math.sqrt(mi * mj / (mi + mj) * kn), rel=1e-14)
    assert (c["mu_static"], c["mu_rolling"], c["no_slip"]) == (0.5, 0.3, False)
    w = ee._core.mix_wall(mat, ri, mi, 1e9, wall_mu=0.2, no_slip=True)
    kw = (2e8 * 2 * ri) * (1e9 * 2 * ri) / (2e8 * 2 * ri + 1e9 * 2 * ri)
    assert w["kn_N_per_m"] == pytest.approx(kw, rel=1e-15)
    assert w["cn_N_s_per_m"] == pytest.approx(2 * eta * math.sqrt(mi * kw), rel=1e-14)
    assert (w["mu_static"], w["no_slip"]) == (0.2, True)
    radii = [ri, rj, 1.0e-3]
    x = [[0.003, 0.003, 0.003], [0.006, 0.006, 0.006], [0.003, 0.006, 0.006]]
    for walls in ([], [5e8]):
        sim = ee.simulation(x, radii, np.eye(3) * 0.01, material=mat, periodic=(True, True, not walls),
                            walls=[ee.wall(0.0, 1, young_Pa=walls[0]), ee.wall(0.01, -1, young_Pa=walls[0])]
                            if walls else [])
        t = ee._core.critical_timestep(radii, mat, walls, 15.0)
        assert t["dt_s"] == sim.dt_s
        # a wall's m/k_n = m (E + E_b) / (E E_b d) never falls below a pair's m / (E d)
        assert t["critical_contact"] == "particle-particle"
