"""Fast tests of the engine-independent verification theory (verify/).

Each test states the physical or numerical fact it checks and its tolerance."""
import math
import os

import numpy as np
import pytest

from verify import inertial, isostatic, registry, wavepaths
from verify import restitution_theory as rt
from verify import timestep_theory as ts

SHARED_TABLES = "/work/shared/reference/thesis_tables.md"


# ---------------------------------------------------------------- restitution (Eq. 3.12)

@pytest.mark.parametrize("eta0", [1 / math.sqrt(2), 1.0])
def test_epsilon_continuous_at_branch_points(eta0):
    # The printed branches on either side of η0 must meet: |ε(η0+h) - ε(η0-h)| is only the
    # slope term (|dε/dη| < 1) times 2h, so < 1e-8 for h = 1e-9; and the stable form at η0
    # must lie between them.
    h = 1e-9
    left = rt.epsilon_branches_literal(eta0 - h)
    right = rt.epsilon_branches_literal(eta0 + h)
    assert abs(right - left) < 1e-8
    assert abs(rt.epsilon(eta0) - 0.5 * (left + right)) < 1e-8


def test_epsilon_at_critical_damping_is_exp_minus_2():
    # Both branch 2 and branch 3 tend to exp(-2) at η = 1 (limit of atan(2δ)/δ, δ → 0).
    assert rt.epsilon(1.0) == pytest.approx(math.exp(-2.0), rel=1e-14)


def test_epsilon_monotone_decreasing():
    e = np.array([rt.log_epsilon(x) for x in np.linspace(0.0, 6.0, 3001)])
    assert np.all(np.diff(e) < 0)


def test_inverse_round_trip():
    # η(ε) then ε(η) returns ε to 1e-12 over [0.01, 0.999], including the ε of the
    # branch points ε(1/√2) and ε(1).
    eps = list(np.linspace(0.01, 0.999, 200)) + [rt.epsilon(1 / math.sqrt(2)), rt.epsilon(1.0)]
    for e in eps:
        assert abs(rt.epsilon(rt.eta_from_epsilon(e)) - e) < 1e-12
    assert rt.eta_from_epsilon(rt.epsilon(1.0)) == pytest.approx(1.0, abs=1e-9)
    assert rt.eta_from_epsilon(rt.epsilon(1 / math.sqrt(2))) == pytest.approx(
        1 / math.sqrt(2), abs=1e-9)


@pytest.mark.parametrize("eta", [0.05, 0.3, 1 / math.sqrt(2), 0.85, 1.0, 1.5, 3.0])
def test_ode_confirms_formula(eta):
    # Integrating m* s'' = -max(0, k s + c s') to the event F = 0 reproduces Eq. 3.12 to 1e-6
    # (the actual agreement is ~1e-12), over-damped η > 1 included.
    eps_ode, t_end, s_end = rt.epsilon_ode(eta)
    assert abs(eps_ode - rt.epsilon(eta)) < 1e-6
    assert s_end > 0  # the force vanishes while the particles still overlap
    assert t_end < math.pi  # so the contact is shorter than the undamped half period


@pytest.mark.parametrize("eta", [0.1, 0.5, 0.9])
def test_ode_attractive_gives_naive_formula(eta):
    # With the dashpot allowed to pull and the contact ending at s = 0, the same ODE gives
    # exp(-πη/√(1-η²)): that relation belongs to the other end-of-contact rule.
    assert abs(rt.epsilon_ode(eta, attractive=True)[0] - rt.epsilon_naive(eta)) < 1e-6


def test_naive_and_force_based_differ_at_eps_03():
    # spec: "the two differ by tens of percent at ε = 0.3"
    ef, en = rt.eta_from_epsilon(0.3), rt.eta_naive(0.3)
    assert 0.2 < (ef - en) / ef < 0.4


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.0001, 1.5, float("nan")])
def test_eta_from_epsilon_rejects_bad(bad):
    with pytest.raises(ValueError, match="eps"):
        rt.eta_from_epsilon(bad)


def test_epsilon_rejects_negative_eta():
    with pytest.raises(ValueError, match="eta"):
        rt.epsilon(-0.1)


# ---------------------------------------------------------------- timestep (Eq. 3.23)

def test_timestep_hand_calculation_campaign1():
    # Equal spheres: m* = m/2, k_n = E d/2 -> m*/k_n = ρπd²/(6E).  With d = 0.4 mm,
    # ρ = 2667, E = 1e8: m = 8.9366e-8 kg, m*/k_n = 2.2342e-12 s², Δt = π/30·√ = 1.5653e-7 s.
    m = 2667 * math.pi * (0.4e-3) ** 3 / 6
    assert m == pytest.approx(8.9366e-8, rel=1e-4)
    dt_hand = math.pi / 30 * math.sqrt(m / (1e8 * 0.4e-3))
    assert dt_hand == pytest.approx(1.5653e-7, rel=1e-4)
    assert ts.campaign1_dt_s() == pytest.approx(dt_hand, rel=1e-13)
    # walls (E = 1e9) are never the critical contact for one material
    assert ts.campaign1_dt_s(walls=True) == pytest.approx(dt_hand, rel=1e-13)


def test_timestep_wall_and_mixed_pairs():
    # A wall contact: m*/k_n = m (1/(E d) + 1/(E_w d)) (1e-13 rel.).  It always exceeds the
    # like-pair value m/(E d), so a wall is never the critical contact, even a soft one.
    mat = (1e-3, 2000.0, 1e9)
    m = 2000 * math.pi * 1e-9 / 6
    r_wall = ts.wall_mass_over_stiffness(mat, 1e7)
    assert r_wall == pytest.approx(m * (1 / 1e6 + 1 / 1e4), rel=1e-13)
    assert ts.critical_ratio([mat], 1e7) == (pytest.approx(m / 1e6, rel=1e-13),
                                            "particle0-particle0")
    # mixed pair by hand: d = 1 mm, E = 1e9 against d = 2 mm, E = 1e8 (same ρ)
    m2 = 8 * m
    k1, k2 = 1e9 * 1e-3, 1e8 * 2e-3
    hand = (m * m2 / (m + m2)) / (k1 * k2 / (k1 + k2))
    assert ts.pair_mass_over_stiffness(mat, (2e-3, 2000.0, 1e8)) == pytest.approx(hand, rel=1e-13)
    # polydisperse: the dmin-dmin pair is critical, Δt ∝ dmin
    assert ts.campaign3_dt_s(1.06e-3, 4e-3) == pytest.approx(
        ts.campaign2_dt_s() * 1.06 / 1.8, rel=1e-12)


@pytest.mark.parametrize("n", [4, 3.9, 0, -1, float("nan")])
def test_timestep_rejects_small_N(n):
    with pytest.raises(ValueError, match="N"):
        ts.campaign1_dt_s(n_steps=n)


def test_timestep_rejects_nonpositive_sizes():
    with pytest.raises(ValueError, match="diameter_m"):
        ts.timestep_s([(0.0, 2650.0, 1e9)])
    with pytest.raises(ValueError, match="density"):
        ts.timestep_s([(1e-3, -1.0, 1e9)])
    with pytest.raises(ValueError, match="E_Pa"):
        ts.timestep_s([(1e-3, 2650.0, 1e9)], E_wall_Pa=0.0)
    with pytest.raises(ValueError, match="dmin_m"):
        ts.campaign3_dt_s(dmin_m=-1e-3)


# ---------------------------------------------------------------- inertial number

def test_inertial_forms_differ_by_sqrt_pi_over_6():
    # m = ρπd³/6 -> sqrt(m/(p d)) = d sqrt(ρ/p) sqrt(π/6): ratio exact to round-off.
    for d, rho, p, g in ((1.8e-3, 2650, 1e5, 0.1), (0.4e-3, 2667, 3e2, 7.0)):
        r = inertial.inertial_number_eq333(g, d, rho, p) / inertial.inertial_number_eq332(g, d, rho, p)
        assert r == pytest.approx(math.sqrt(math.pi / 6), rel=1e-14)


def test_campaign2_max_strain_rate():
    # γ̇ = I/(d sqrt(ρ/p)) = 2.5e-3/(1.8e-3·sqrt(2650/1e5)) = 8.532 1/s
    g = inertial.max_strain_rate_per_s(1.8e-3, 2650, 1e5, 2.5e-3)
    assert g == pytest.approx(2.5e-3 / (1.8e-3 * math.sqrt(0.0265)), rel=1e-14)
    assert g == pytest.approx(8.532, abs=1e-3)
    ok, I, msg = inertial.check_rate(1.01 * g, 1.8e-3, 2650, 1e5, 2.5e-3)
    assert not ok and I == pytest.approx(2.525e-3, rel=1e-12) and "OVER" in msg
    assert inertial.check_rate(0.99 * g, 1.8e-3, 2650, 1e5)[0]


def test_require_quasistatic_raises_with_numbers():
    with pytest.raises(ValueError, match=r"I = 5\.86"):
        inertial.require_quasistatic(20.0, 1.8e-3, 2650, 1e5)
    with pytest.raises(ValueError, match="p_Pa"):
        inertial.inertial_number_eq332(1.0, 1e-3, 2650, 0.0)


# ---------------------------------------------------------------- isostatic bound

def test_zmin_limits():
    # 12/(5 - 2fs - 2fr): 2.4 with nothing mobilised, 4 with fr = 1 (or fs = 1), 12 at both.
    assert isostatic.zmin(0, 0) == pytest.approx(2.4, abs=1e-14)
    assert isostatic.zmin(0, 1) == pytest.approx(4.0, abs=1e-14)
    assert isostatic.zmin(1, 0) == pytest.approx(4.0, abs=1e-14)
    assert isostatic.zmin(1, 1) == pytest.approx(12.0, abs=1e-14)


def test_zmin_equals_general_count_without_twisting():
    # The formula is the count with 6 dof, 1 + 2 + 2 unknowns, losses 2 and 2.
    for fs in np.linspace(0, 1, 7):
        for fr in np.linspace(0, 1, 7):
            assert isostatic.constraint_count_zmin(fs, fr) == pytest.approx(
                isostatic.zmin(fs, fr), rel=1e-14)
    # with twisting resistance (3 moment unknowns) the sticking bound is 2
    assert isostatic.constraint_count_zmin(0, 0, n_moment=3) == pytest.approx(2.0, abs=1e-14)
    # frictionless spheres: 6; frictional without rolling resistance: 4
    assert isostatic.constraint_count_zmin(0, 0, frictionless=True) == 6.0
    assert isostatic.constraint_count_zmin(0, 0, n_moment=0) == pytest.approx(4.0, abs=1e-14)


@pytest.mark.parametrize("args,name", [((-0.1, 0), "fs"), ((0, 1.1), "fr"),
                                       ((float("nan"), 0), "fs")])
def test_zmin_rejects_bad(args, name):
    with pytest.raises(ValueError, match=name):
        isostatic.zmin(*args)


# ---------------------------------------------------------------- wave paths

def test_rayleigh_constants_incompressible():
    # c/β = 0.9553 (ξ = 0.9126), γ_β = 0.2956, so γ_α - γ_β = 0.704 and 1 - ξ/2 = 0.544 (1e-3)
    c = wavepaths.rayleigh_constants()
    assert abs(wavepaths.rayleigh_secular(c["c2_over_beta2"])) < 1e-12
    assert c["c_over_beta"] == pytest.approx(0.9553, abs=1e-4)
    assert abs(c["decay_gamma_alpha_minus_gamma_beta"] - 0.704) < 1e-3
    assert abs(c["b_one_minus_c2_over_2beta2"] - 0.544) < 1e-3
    assert c["rsn_deep_limit"] == pytest.approx(2 / c["b_one_minus_c2_over_2beta2"], rel=1e-14)


def test_rayleigh_poisson_025_textbook():
    # Textbook value (Achenbach): c_R/β = 0.9194 for ν = 0.25.
    c = wavepaths.rayleigh_constants(wavepaths.alpha_over_beta_from_poisson(0.25))
    assert c["c_over_beta"] == pytest.approx(0.9194, abs=1e-4)


def test_rsn_formula_at_a_depth():
    # At z/λ = 0.05 (kz = 0.31416): X = e^{0.70440·0.31416} = 1.24782,
    # RSN = 2·0.24782/(1 - 0.54369·1.24782) = 1.5402 (hand calculation, 1e-4)
    assert wavepaths.rsn_thesis(0.05) == pytest.approx(1.5402, abs=1e-4)
    assert wavepaths.rsn_general(0.05) == pytest.approx(wavepaths.rsn_thesis(0.05), rel=1e-12)
    # depths returned by the inverse give the requested RSN back
    for r in (0.25, 1.0, 4.0):
        for z in wavepaths.rsn_depths_z_over_lambda(r):
            assert wavepaths.rsn_thesis(z) == pytest.approx(r, rel=1e-10)
    # deep limit and pole
    c = wavepaths.rayleigh_constants()
    assert wavepaths.rsn_general(20.0) == pytest.approx(c["rsn_deep_limit"], rel=1e-10)
    assert wavepaths.rsn_general(c["rsn_pole_z_over_lambda"] * (1 - 1e-9)) > 1e6
    assert wavepaths.rsn_general(0.0) == 0.0


def test_love_dispersion_root():
    ex = wavepaths.LOVE_EXAMPLE
    m = wavepaths.love_fundamental(**ex)
    assert ex["beta1_m_per_s"] < m["c_m_per_s"] < ex["beta2_m_per_s"]
    assert abs(wavepaths.love_dispersion_residual(m["c_m_per_s"], **ex)) < 1e-9
    assert 0 < m["kHnu1"] < math.pi / 2  # fundamental mode
    # AR: 0 at the surface, ν1 tan(kν1 z) in the layer, ν2 in the half-space
    assert wavepaths.love_ar(0.0, **ex) == 0.0
    z = wavepaths.love_depth_for_ar(1.0, **ex)
    assert wavepaths.love_ar(z, **ex) == pytest.approx(1.0, rel=1e-12)
    assert wavepaths.love_ar(2 * ex["H_m"], **ex) == pytest.approx(m["nu2"], rel=1e-14)


def test_love_rejects_bad():
    ex = dict(wavepaths.LOVE_EXAMPLE, beta2_m_per_s=100.0)
    with pytest.raises(ValueError, match="beta2_m_per_s"):
        wavepaths.love_fundamental(**ex)
    with pytest.raises(ValueError, match="H_m"):
        wavepaths.love_fundamental(**dict(wavepaths.LOVE_EXAMPLE, H_m=0.0))


def test_sh_reference_round_trip():
    # SH at γ: increment per cycle 4γ/√3 (the strain runs 4γ per cycle); scaling SH to
    # itself returns γ = 1 % exactly.
    assert wavepaths.sh_reference_increment(0.01) == pytest.approx(0.04 / math.sqrt(3), rel=1e-12)
    a = wavepaths.equal_strain_amplitudes(0.01, 2000, keys=("SHH", "SHV"))
    assert a["SHH"]["gxy"] == pytest.approx(0.01, rel=1e-12)
    assert a["SHV"]["gyz"] == pytest.approx(0.01, rel=1e-12)


def test_equal_increment_across_nine_paths():
    amps = wavepaths.equal_strain_amplitudes(0.01, 20000)
    assert set(amps) == set(wavepaths.PATH_KEYS)
    ref = wavepaths.sh_reference_increment(0.01, 20000)
    for k, a in amps.items():
        assert set(a) == {"eps", "gxy", "gyz", "gzx"}
        assert wavepaths.eqv_increment_per_cycle(a, 20000) == pytest.approx(ref, rel=1e-4)
        # and the exact (elliptic integral) increment agrees with the numerical one
        assert wavepaths.eqv_increment_closed_form(a) == pytest.approx(ref, rel=1e-6)
    # ratios as defined: AR = gyz/gxy, RSN = gzx/eps
    assert amps["Love_AR4"]["gyz"] / amps["Love_AR4"]["gxy"] == pytest.approx(4, rel=1e-12)
    assert amps["Rayleigh_RSN4"]["gzx"] / amps["Rayleigh_RSN4"]["eps"] == pytest.approx(4, rel=1e-12)
    # known values: Love AR=1: 2/π %, pure shear 0.5 %
    assert amps["Love_AR1"]["gxy"] == pytest.approx(0.02 / math.pi, rel=1e-6)
    assert amps["Rayleigh_RSN0"]["eps"] == pytest.approx(0.005, rel=1e-9)


def test_comparison_flags_rows():
    rows = {r["path"]: r for r in wavepaths.compare_with_printed()}
    flagged = {k for k, r in rows.items() if not r["matches"]}
    assert flagged == {"Love_AR0.25", "Love_AR4", "Rayleigh_RSN4"}
    assert "Love_AR4" in rows["Love_AR0.25"]["finding"]
    assert "columns swapped" in rows["Rayleigh_RSN4"]["finding"]
    assert rows["Rayleigh_RSN4"]["printed_increment_over_SH"] > 1.6


@pytest.mark.skipif(not os.path.exists(SHARED_TABLES), reason="shared reference not present")
def test_printed_table_copy_matches_reference_file():
    assert wavepaths.read_printed_table(SHARED_TABLES) == wavepaths.PRINTED_TABLE_4_2_PERCENT


def test_path_key_rejects_bad():
    with pytest.raises(ValueError, match="key"):
        wavepaths.path_shape("Bogus")
    with pytest.raises(ValueError, match="z_over_lambda"):
        wavepaths.rsn_thesis(-0.1)


# ---------------------------------------------------------------- registry

def test_registry_runs_and_skips_gracefully():
    res = registry.run_checks(["timestep", "isostatic", "crossengine"], quick=True)
    assert res["timestep"]["status"] == "ok"
    assert res["timestep"]["campaign1_dt_s"] == pytest.approx(ts.campaign1_dt_s(), rel=1e-15)
    assert res["isostatic"]["zmin_no_sliding_no_rolling"] == pytest.approx(2.4)
    st = res["crossengine"]["status"]
    import shutil
    if shutil.which("yade"):          # setup installs it: the quick cross-engine check must pass
        assert st == "ok", res["crossengine"]
    else:
        assert st.startswith("not available"), res["crossengine"]
    with pytest.raises(ValueError, match="names"):
        registry.run_checks(["nonsense"])
