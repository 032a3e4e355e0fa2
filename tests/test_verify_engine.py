"""Small versions of the engine checks (verify/checks_*.py, walls.py), asserting physical facts
with stated tolerances. Run: /usr/bin/python3 -m pytest -q tests/test_verify_engine.py
(about 30 s on 2 cores with a warm cache under /tmp/dem_verify_cache; the first run makes a
200-particle specimen and a 120-particle jammed packing, about 15 s more). The YADE test is
skipped only when `yade` is not installed.
"""
import math
import shutil

import numpy as np
import pytest

ee = pytest.importorskip("engine_ext")

from verify import collisions as C  # noqa: E402
from verify import engine_common as ec  # noqa: E402
from verify import granular as G  # noqa: E402
from verify import hardcases as HC  # noqa: E402
from verify import stability as ST  # noqa: E402
from verify.restitution_theory import epsilon as eps_of_eta  # noqa: E402


# ---------------------------------------------------------------------------------------
# restitution
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("eps", [0.3, 0.9])
def test_calibrated_head_on_N15_within_half_percent(eps):
    eta, eps_c, _ = C.calibrate_eta(eps, 15, K=4)
    m = C.measure("head_on_equal", eps, 15, eta=eta, K=4)
    assert abs(m["eps_mean"] / eps - 1) < 0.005
    # calibration lowers eta slightly below Eq. 3.12 at N = 15 (the integrator over-damps)
    assert eta < ee.damping_ratio_from_restitution(eps)


@pytest.mark.parametrize("eps", [0.05, 0.3, 0.7])
def test_plain_eq312_N100_within_1p5_percent(eps):
    m = C.measure("head_on_equal", eps, 100, K=4)
    assert abs(m["eps_mean"] / eps - 1) < 0.015


def test_observed_order_above_1p5():
    out = C.order_sweep(eps_list=(0.3,), N_list=(8, 12, 20, 30, 50), K=4, fit_range=(8, 50))
    assert out["fits"]["0.3"]["order_mean"] > 1.5


def test_scale_free_cases_and_oblique():
    """Mass ratio (by radius) and a wall give the head-on value to round-off (the discrete
    contact depends only on omega0 dt and eta); oblique impacts within 0.1 %."""
    ref = C.measure("head_on_equal", 0.3, 15, K=2)["eps_mean"]
    for case in ("head_on_mass8", "head_on_mass1000", "wall"):
        assert abs(C.measure(case, 0.3, 15, K=2)["eps_mean"] / ref - 1) < 1e-6, case
    for case in ("oblique30", "oblique60_rolling", "wall_oblique30_rolling"):
        assert abs(C.measure(case, 0.3, 15, K=2)["eps_mean"] / ref - 1) < 1e-3, case


# ---------------------------------------------------------------------------------------
# timestep
# ---------------------------------------------------------------------------------------
def test_stability_limit_undamped_within_10_percent():
    r = ST.bisect_dt("normal", 0.0, False, rel_tol=5e-3, steps=1500)
    assert abs(r["a_crit_measured"] / 2.0 - 1) < 0.10      # omega dt = 2
    assert abs(r["rel_diff"]) < 0.01


def test_stability_limit_damped_matches_extrapolated_dashpot_polynomial():
    r = ST.bisect_dt("normal", 0.5, False, rel_tol=5e-3, steps=1500)
    # zeta = sqrt(2) eta for the chain's alternating mode; analytic a_crit(0.707) = 0.636
    assert abs(r["a_crit_analytic"] - 0.6357) < 1e-3
    assert abs(r["rel_diff"]) < 0.02


def test_tangential_rotational_limit():
    r = ST.bisect_dt("tangential", 0.0, False, rel_tol=5e-3, steps=1500)
    assert abs(r["omega_over_omega0"] - math.sqrt(5.0)) < 0.02   # 4 spheres spinning alike
    assert abs(r["rel_diff"]) < 0.02


def test_energy_leapfrog_shadow_conserved():
    rows = ST.energy_drift(N_list=(4, 15), periods=10, samples=50)
    for r in rows:
        assert r["max_rel_error_shadow"] < 1e-5
        assert abs(r["max_rel_error_centred"] / r["leapfrog_bound_centred"] - 1) < 0.05


# ---------------------------------------------------------------------------------------
# hard cases
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("eta", [1.0 / math.sqrt(2.0), 1.0, 3.0])
def test_damping_extremes_finite_bounded(eta):
    target = eps_of_eta(eta)
    m = C.measure("head_on_equal", target, 15, eta=eta, K=4)
    assert all(math.isfinite(x) and 0.0 <= x <= 1.0 for x in m["eps_by_phase"])
    assert abs(m["eps_mean"] / target - 1) < 0.10
    m100 = C.measure("head_on_equal", target, 100, eta=eta, K=2)
    assert abs(m100["eps_mean"] / target - 1) < 0.002


def test_eps_0999():
    m = C.measure("head_on_equal", 0.999, 15, K=4)
    assert abs(m["eps_mean"] / 0.999 - 1) < 1e-4 and m["eps_max"] <= 1.0 + 1e-12


def test_stiff_wall_and_polydisperse_timestep():
    w = HC.stiff_wall(100.0)
    assert abs(w["dt_rel_diff_vs_min"]) < 1e-12
    assert abs(w["rel_error"]) < 0.015
    p = HC.polydisperse(n=60, steps=4000)
    assert abs(p["dt_rel_diff"]) < 1e-12 and p["critical_contact"] == "particle-particle"
    assert p["instability"] is None and p["stress_finite"]


def test_no_contacts_measures_finite():
    """A contact-free (liquefied) state: no division by zero anywhere."""
    from studies.specimen.prepare import random_cloud
    x, r, H = random_cloud(40, ec.R_M, solid_fraction=0.05, seed=1)
    sim = ee.simulation(x, r, H, material=ec.material(), options=ec.options())
    sim.run(5)
    st = sim.contact_stats()
    assert st["n_contacts"] == 0 and st["Z"] == 0.0 and st["Zm"] == 0.0
    for k in ("sliding_fraction", "rolling_limit_fraction", "mean_overlap_ratio", "mean_normal_force_N"):
        assert math.isfinite(st[k]) and st[k] == 0.0
    assert np.all(np.asarray(st["fabric"]) == 0.0)
    assert np.all(sim.stress_Pa() == 0.0)
    f = G.flag_below_zmin(sim)
    assert f["below"] and f["Zm"] == 0.0 and math.isfinite(f["zmin_applicable"])
    path = ee.strain_path(frequency_hz=1.0 / (400 * sim.dt_s), ramp_cycles=0.0, gxy=0.01, liquefaction_p_Pa=1.0)
    sim.set_strain_path(path)
    _, stop = sim.run(1000)
    assert stop == "liquefied"


def test_large_shear_flips_constant_volume():
    r = HC.large_shear("test", I=0.3, gamma_end=1.0, samples=20)
    assert r["flips"] >= 1 and r["tilt_consistent"]
    assert r["max_abs_dV_over_V"] < 1e-12 and r["stress_finite"] and r["instability"] is None


def test_long_constant_volume_short():
    r = HC.long_cv(steps=100_000, chunk=50_000)
    assert r["max_abs_dV_over_V"] < 1e-13


# ---------------------------------------------------------------------------------------
# inertial number, isostatic
# ---------------------------------------------------------------------------------------
def test_inertial_rate_effect():
    """At constant volume, q/p' at 2 % is rate-independent between I = 3e-3 and 3e-2 (within
    5 %), and the fastest rate (I = 1) raises p' measurably."""
    rows, s = G.inertial_sweep("test", I_list=(3e-3, 3e-2, 1.0), gamma_end=0.02, window=(0.018, 0.02))
    assert all(math.isfinite(r["q_over_p"]) and r["p_end_Pa"] > 0 for r in rows)
    assert abs(rows[0]["q_over_p"] / rows[1]["q_over_p"] - 1) < 0.05
    assert rows[2]["p_end_Pa"] > 1.05 * rows[0]["p_end_Pa"]


def test_isostatic_frictional_no_rolling():
    sim, info = G.jammed_packing(0.5, 0.0, n=120, p_Pa=2e4, seed=5)
    f = G.flag_below_zmin(sim)
    assert f["zmin_applicable"] == pytest.approx(12.0 / (3.0 - 2.0 * f["fs"]))
    assert f["Zm"] >= 0.97 * f["zmin_applicable"]
    assert f["Zm"] < 6.0        # frictional packings are looser than frictionless ones


# ---------------------------------------------------------------------------------------
# cross-engine
# ---------------------------------------------------------------------------------------
@pytest.mark.skipif(shutil.which("yade") is None, reason="yade is not installed")
def test_crossengine_first_step_forces():
    from verify import crossengine as X
    r = X.first_step("test")
    assert r["only_engine"] == 0 and r["only_yade"] == 0 and r["n_common"] > 100
    assert r["first_step_max_rel_force_diff"] < 1e-6
    assert r["max_moment_diff_after_Rr_correction"] < 1e-9


# ---------------------------------------------------------------------------------------
# walls (verify/walls.py)
# ---------------------------------------------------------------------------------------
def test_walls_check_passes_its_own_derivations():
    """verify's walls check, quick: wall restitution equals the pair's at the same N and phase
    (1e-9) and Eq. 3.12 within 2.5 % (N = 15) / 0.05 % (N = 100); sliding ends at 5/7 v0 (0.5 %)
    after 2 v0/(7 mu g) (2 %); the rolling limit stops a spin in omega0 I/(mu_r R F_n) (3 %); the
    energy balance with a moving lid closes to 0.5 % of the boundary work; the box keeps its
    volume to 1e-12; the wall servo reaches its target (0.5 %)."""
    from verify import walls as W
    out = W.walls(quick=True)
    bad = [a for a in out["assertions"] if not a["ok"]]
    assert not bad, bad
