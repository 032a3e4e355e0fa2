"""Walls: the one contact kernel on particle-wall contacts, the box that deforms with F(t), and
the wall servo, each against a result derived here, independently of the engine's code.

* restitution of a sphere on a wall against Eq. 3.12 (verify.restitution_theory's own
  evaluation), phase-averaged, at N = 15 and N = 100 (verify.collisions' wall case);
* sliding: a sphere launched along a rough floor without spin slides at |F_t| = mu F_n for
  t = 2 v0 / (7 mu g), then rolls at v = 5/7 v0 (uniform sphere, no rolling resistance);
* rolling limit: a sphere spinning on a frictionless floor stops in omega0 I / (mu_r R F_n);
* energy: spheres pressed and released by a moving rough lid; kinetic + elastic + dissipated
  - boundary work, against the boundary work;
* the box: six cell-face walls under an isochoric strain path keep det H to round-off;
* the wall servo: F_n / A reaches its target within its tolerance.
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import collisions as C
from . import engine_common as ec
from . import restitution_theory as RT
from .registry import assertion, register

G = 9.81


def _floor_sphere(mu, mu_r, no_roll=False, energy=False, r=1e-3):
    e = ec.ee()
    mat = ec.material(restitution=0.3, mu=0.5, mu_rolling=0.0, E=1e8)
    w = e.plane_wall((0, 0, 0), (0, 0, 1), young_Pa=1e8, mu=mu, mu_rolling=mu_r, no_roll=no_roll)
    sim = e.simulation(np.array([[0.01, 0.01, r]]), [r], np.eye(3) * 0.02, material=mat, walls=[w],
                       periodic=(True, True, False), options=ec.options(energy=energy, gravity_m_per_s2=(0, 0, -G)))
    sim.run(20000)  # at rest under gravity
    return sim


def sliding_case(mu=0.5, v0=0.05):
    sim = _floor_sphere(mu, 0.0)
    sim.velocities_m_per_s = np.array([[v0, 0.0, 0.0]])
    sim.spins_rad_per_s = np.zeros((1, 3))
    slide, ratio = 0, []
    for _ in range(4000):
        sim.run(5)
        c = sim.wall_contacts()
        if len(c["sliding"]) and c["sliding"][0]:
            slide += 5
            ratio.append(np.linalg.norm(c["tangential_force_on_particle_N"][0]) / (mu * c["normal_force_N"][0]))
    t_theory = 2 * v0 / (7 * mu * G)
    v = sim.velocities_m_per_s[0, 0]
    return dict(v_final_over_v0=v / v0, v_theory=5.0 / 7.0, sliding_time_s=slide * sim.dt_s,
                sliding_time_theory_s=t_theory, ft_over_mu_fn_max_dev=float(np.max(np.abs(np.array(ratio) - 1)))
                if ratio else float("nan"), rolling_check=sim.spins_rad_per_s[0, 1] * 1e-3 / v)


def rolling_case(mu_r=0.3, w0=100.0, r=1e-3):
    sim = _floor_sphere(0.0, mu_r)
    sim.spins_rad_per_s = np.array([[0.0, w0, 0.0]])
    m = sim.masses_kg[0]
    I = 0.4 * m * r * r
    t_theory = w0 * I / (mu_r * r * m * G)  # R_r = |r| ~ r for a wall
    n = int(math.ceil(1.5 * t_theory / sim.dt_s))
    t_stop = None
    for k in range(0, n, 50):
        sim.run(50)
        if t_stop is None and abs(sim.spins_rad_per_s[0, 1]) < 1e-3 * w0:
            t_stop = sim.time_s - 20000 * sim.dt_s
    return dict(stop_time_s=t_stop, stop_time_theory_s=t_theory)


def energy_case():
    e = ec.ee()
    r, a = 1e-3, 2.4e-3
    idx = np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = (idx + 0.5) * a + np.array([1, 0, 0.5]) * 0.1e-3 * (idx.sum(1) % 2)[:, None]
    lid = e.plane_wall((0, 0, 3 * a + 0.2e-3), (0, 0, -1), young_Pa=1e8, mu=0.5, mu_rolling=0.2)
    floor = e.plane_wall((0, 0, 0), (0, 0, 1), young_Pa=1e8, mu=0.5, mu_rolling=0.2)
    sim = e.simulation(x, [r] * len(x), np.eye(3) * 3 * a, material=ec.material(E=1e8), periodic=(True, True, False),
                       walls=[floor, lid], options=ec.options(energy=True))

    def total():
        q = sim.energy()
        return (q["kinetic_J"] + q["elastic_J"] + q["dissipated_normal_J"] + q["dissipated_sliding_J"]
                + q["dissipated_rolling_J"] - q["boundary_work_J"] - q["gravity_work_J"])
    sim.set_wall_velocity(1, (0.002, 0.001, -0.05))
    sim.run(12000)
    W = sim.energy()["boundary_work_J"]
    res_pressed = total()
    sim.set_wall_velocity(1, (0.0, 0.0, 0.2))
    sim.run(12000)
    q = sim.energy()
    return dict(boundary_work_J=W, residual_pressed_J=res_pressed, residual_released_J=total(),
                dissipated_rolling_J=q["dissipated_rolling_J"], lid_force_after_N=float(sim.walls()[1]["normal_force_N"]))


def box_case():
    e = ec.ee()
    r, a = 2e-4, 4.6e-4
    idx = np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = (idx + 0.5) * a
    sim = e.simulation(x, [r] * len(x), np.eye(3) * 5 * a, material=ec.material(E=1e8), periodic=(False,) * 3,
                       walls=e.box_walls(young_Pa=1e9), options=ec.options())
    V0 = np.linalg.det(sim.cell_H_m)
    sim.set_strain_path(e.strain_path(frequency_hz=200.0, ramp_cycles=0.0, pure_shear=0.01, gzx=0.01, gxy=0.005,
                                      phases_rad={"gzx": math.pi / 2}))
    dev = 0.0
    for _ in range(8):
        sim.run(2000)
        dev = max(dev, abs(np.linalg.det(sim.cell_H_m) / V0 - 1), abs(sim.volume_m3 / V0 - 1))
    return dict(max_abs_volume_rel=dev, steps=16000)


def servo_case(target_Pa=2e4):
    e = ec.ee()
    r = 5e-4
    idx = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = (idx + 0.5) * 1.02e-3
    L = 4 * 1.02e-3
    sim = e.simulation(x, [r] * len(x), np.diag([L, L, 6e-3]), material=ec.material(), periodic=(True, True, False),
                       walls=[e.wall(0.0, +1), e.wall(L + 0.2e-3, -1)], options=ec.options(local_damping=0.2))
    sim.set_wall_servo(1, target_Pa, max_speed_m_per_s=0.05, stress_tolerance=5e-3, hold_steps=20)
    steps, stop = sim.run(2_000_000)
    return dict(stop=stop, steps=steps, sigma_n_Pa=sim.wall_stresses()[1]["normal_stress_Pa"], target_Pa=target_Pa)


@register("walls", description="the contact kernel on walls, the deforming box, the wall servo")
def walls(quick=False):
    t0 = time.perf_counter()
    K = 4 if quick else 8
    eps_list = (0.05, 0.3, 0.9) if quick else C.EPS_TABLE
    rest = []
    for eps in eps_list:
        for N in (15, 100):
            got = [C.collide("wall", eps, N, phase=ph)["eps"] for ph in C.phases(K)]
            pair = [C.collide("head_on_equal", eps, N, phase=ph)["eps"] for ph in C.phases(K)]
            target = RT.epsilon(RT.eta_from_epsilon(eps))  # the restitution Eq. 3.12 asks for (= eps)
            rest.append(dict(eps=eps, N=N, eps_measured=float(np.mean(got)),
                             rel_error=float(np.mean(got) / target - 1), spread=float(np.ptp(got) / target),
                             wall_minus_pair=float(np.max(np.abs(np.array(got) - np.array(pair))))))
    sl, ro, en, bx, sv = sliding_case(), rolling_case(), energy_case(), box_case(), servo_case()
    worst15 = max(abs(q["rel_error"]) for q in rest if q["N"] == 15)
    worst100 = max(abs(q["rel_error"]) for q in rest if q["N"] == 100)
    # The linear law is scale-free: at the same N (of the contact itself) and start phase, a
    # wall contact (m* = m) and a head-on pair (m* = m/2) are the same oscillator.
    same = max(q["wall_minus_pair"] for q in rest)
    a = [assertion("wall_restitution_equals_pair_restitution", same, 1e-9),
         assertion("wall_restitution_worst_rel_error_N15", worst15, 0.025),
         assertion("wall_restitution_worst_rel_error_N100", worst100, 5e-4),
         assertion("sliding_v_final_vs_5_7", sl["v_final_over_v0"] / sl["v_theory"] - 1, 0.005),
         assertion("sliding_time_vs_2v0_7mug", sl["sliding_time_s"] / sl["sliding_time_theory_s"] - 1, 0.02),
         assertion("sliding_ft_over_mu_fn", sl["ft_over_mu_fn_max_dev"], 1e-9),
         assertion("rolling_stop_time_vs_theory", (ro["stop_time_s"] or 0) / ro["stop_time_theory_s"] - 1, 0.03),
         assertion("energy_residual_over_boundary_work_pressed", en["residual_pressed_J"] / en["boundary_work_J"], 5e-3),
         assertion("energy_residual_over_boundary_work_released", en["residual_released_J"] / en["boundary_work_J"], 5e-3),
         assertion("box_volume_rel", bx["max_abs_volume_rel"], 1e-12),
         assertion("servo_sigma_n_rel_error", sv["sigma_n_Pa"] / sv["target_Pa"] - 1, 5e-3,
                   ok=sv["stop"] == "servo_converged" and abs(sv["sigma_n_Pa"] / sv["target_Pa"] - 1) <= 5e-3)]
    table = "\n".join(f"| {q['eps']:g} | {q['N']} | {q['eps_measured']:.6f} | {100 * q['rel_error']:+.4f} % |"
                      for q in rest)
    md = f"""Sphere on a wall (wall E = particle E, m* = m; N is Eq. 3.23's for the wall contact itself),
phase-averaged over {K} contact start phases, against Eq. 3.12 evaluated by verify.restitution_theory.
Each start phase gives the same restitution as a head-on pair at that N (largest difference
{same:.1e}: the linear law is scale-free).

| eps | N | measured | error |
|---|---|---|---|
{table}

Sliding (mu = 0.5, v0 = 0.05 m/s, no spin): v_final / v0 = {sl['v_final_over_v0']:.5f} (5/7 = {5 / 7:.5f});
sliding lasted {sl['sliding_time_s'] * 1e3:.4f} ms against 2 v0 / (7 mu g) = {sl['sliding_time_theory_s'] * 1e3:.4f} ms;
|F_t| / (mu F_n) - 1 while sliding at most {sl['ft_over_mu_fn_max_dev']:.1e}.
Rolling limit (mu_r = 0.3, omega0 = 100 rad/s, frictionless floor): the spin stopped after
{(ro['stop_time_s'] or float('nan')) * 1e3:.3f} ms against omega0 I / (mu_r R F_n) = {ro['stop_time_theory_s'] * 1e3:.3f} ms.
Energy (27 spheres, rough floor and lid; the lid presses at 0.05 m/s, then lifts off): residual
{en['residual_pressed_J'] / en['boundary_work_J']:.2e} of the boundary work when pressed and
{en['residual_released_J'] / en['boundary_work_J']:.2e} after release (dissipated rolling
{en['dissipated_rolling_J']:.3e} J, boundary work {en['boundary_work_J']:.3e} J).
Box of six cell-face walls under an isochoric path: |V / V0 - 1| <= {bx['max_abs_volume_rel']:.1e} over {bx['steps']} steps.
Wall servo: F_n / A = {sv['sigma_n_Pa'] / 1e3:.3f} kPa for a {sv['target_Pa'] / 1e3:g} kPa target ({sv['stop']}, {sv['steps']} steps).
"""
    figures = dict(restitution=rest, wall_minus_pair_max=same, sliding=sl, rolling=ro, energy=en, box=bx, servo=sv,
                   wall_restitution_worst_rel_error_N15=worst15, wall_restitution_worst_rel_error_N100=worst100,
                   wall_s=time.perf_counter() - t0)
    return {"figures": figures, "markdown": md, "assertions": a}
