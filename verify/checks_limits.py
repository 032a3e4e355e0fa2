"""Engine checks, limits: hard cases (extreme parameters and states) and speed against error."""
from __future__ import annotations

import math
import time

import numpy as np

from .registry import assertion, register
from . import hardcases as HC
from . import speed as SP
from .check_helpers import _fig


@register("hardcases", description="extreme parameters and states: finite, bounded, measured error")
def hardcases(quick=False):
    t0 = time.perf_counter()
    damp = HC.damping_cases(K=8 if quick else 16)
    over = HC.overdamped_coarse(K=8 if quick else 16)
    wall = HC.stiff_wall()
    poly = HC.polydisperse(n=150 if quick else 500)
    liq = HC.liquefied("quick" if quick else "full")
    shear = HC.large_shear("quick" if quick else "full", I=0.1 if quick else 0.01)
    longcv = HC.long_cv(steps=1_000_000 if quick else 10_000_000)
    curve = shear.pop("curve")
    figs = {"damping": damp, "overdamped_coarse_N": over, "stiff_wall": wall, "polydisperse": poly,
            "liquefied": liq, "large_shear": shear, "long_constant_volume": longcv, "run_wall_s": time.perf_counter() - t0}
    d15 = [r for r in damp if r["N"] == 15]
    d100 = [r for r in damp if r["N"] == 100]
    o15 = [r for r in over if r["N"] == 15][0]
    asserts = [
        assertion("η ∈ {1/√2, 1, 1.5, 3}, ε = 0.999: every ε finite and in [0, 1]", 0.0 if all(r["finite_bounded"] for r in damp) else 1.0, 0.0),
        assertion("those at N = 100: max |ε/ε(η) − 1|", max(abs(r["rel_error"]) for r in d100), 0.002),
        assertion("those at N = 15: max |ε/ε(η) − 1|", max(abs(r["rel_error"]) for r in d15), 0.10),
        assertion("ε = 0.999 at N = 15: |ε/0.999 − 1|", [r for r in d15 if r["case"] == "eps=0.999"][0]["rel_error"], 1e-4),
        assertion("ε = 0.05 (η ≈ 1.95) at N = 15: ε in [0, 1], error", o15["rel_error"], 0.05,
                  ok=0 <= o15["eps_min"] and o15["eps_max"] <= 1 and abs(o15["rel_error"]) < 0.05),
        assertion("stiff wall 100×: dt = min(pair, wall contact) of Eq. 3.23 (relative)", wall["dt_rel_diff_vs_min"], 1e-12),
        assertion("stiff wall 100×: wall collision ε error at N = 15", wall["rel_error"], 0.015),
        assertion("polydisperse 1:3: dt of the smallest pair (relative)", poly["dt_rel_diff"], 1e-12),
        assertion("polydisperse 1:3: compression stable, overlap < 5 % of d", poly["max_overlap_ratio"], 0.05,
                  ok=poly["instability"] is None and poly["max_overlap_ratio"] < 0.05 and poly["stress_finite"]),
        assertion("liquefied: no contacts, all measures finite, stress zero", liq["stress_abs_max_Pa"], 0.0,
                  ok=liq["n_contacts"] == 0 and liq["all_finite"] and liq["stress_abs_max_Pa"] == 0.0),
        assertion("liquefied: strain path stops 'liquefied'", 0.0 if liq["strain_path_stop"] == "liquefied" else 1.0, 0.0),
        assertion("γ = 100 %: cell flipped, tilt = γ − flips", shear["flips"], 1, ok=shear["flips"] >= 1 and shear["tilt_consistent"]),
        assertion("γ = 100 %: |ΔV/V|", shear["max_abs_dV_over_V"], 1e-12, ok=shear["max_abs_dV_over_V"] <= 1e-12 and shear["stress_finite"]),
        assertion(f"long constant-volume run ({longcv['steps']:.0e} steps): max |ΔV/V|", longcv["max_abs_dV_over_V"], 1e-12),
    ]
    dtab = "\n".join(f"| {r['case']} | {r['eta']:.5g} | {r['N']} | {r['eps_eq312']:.6f} | {r['eps_mean']:.6f} | "
                     f"{r['eps_min']:.5f}…{r['eps_max']:.5f} | {100 * r['rel_error']:+.3f} % | {r['episodes_max']} |" for r in damp)
    otab = "\n".join(f"| {r['N']} | {r['eta_pi_over_N']:.2f} | {r['eps_mean']:.4f} | {r['eps_min']:.4f}…{r['eps_max']:.4f} | "
                     f"{100 * r['rel_error']:+.1f} % | {r['episodes_max']} | {'**yes**' if r['energy_created'] else 'no'} |" for r in over)
    md = f"""**Hard cases.** Each must give finite, bounded results; the error is measured.

*Damping extremes* (head-on equal spheres, mean over the start phases, η set directly):

| case | η | N | ε(η) Eq. 3.12 | ε measured | range over phases | error | contact episodes |
|---|---|---|---|---|---|---|---|
{dtab}

*Over-damped at coarse N* (ε = 0.05, η = {over[0]['eta']:.3f}): the first step's dashpot impulse
is about η·π/N of the approach speed; near or above 1 the contact can end after a step or two
with the wrong speed, or even create energy (ε > 1):

| N | η·π/N | mean ε | range | error | max episodes | ε > 1? |
|---|---|---|---|---|---|---|
{otab}

*Stiff wall* (E_wall = 100 E): Eq. 3.23 for the wall contact gives {wall['dt_wall_contact_s']:.5e} s, for a
pair {wall['dt_pair_s']:.5e} s; the record chose {wall['dt_record_s']:.5e} s ({wall['critical_contact']}): a wall contact has
m*/k_n = {wall['wall_over_pair_mass_stiffness_ratio']:.3f} times the pair's even at 100×, so walls are never
critical when like pairs can occur. A wall collision at N = 15 of its own contact: ε = {wall['eps_mean']:.5f}
for 0.3 ({100 * wall['rel_error']:+.2f} %, as for pairs).

*Polydisperse 1:3* ({poly['n']} spheres, size ratio {poly['size_ratio']:.2f}): dt = {poly['dt_record_s']:.5e} s =
the smallest pair's Eq. 3.23 value (relative difference {poly['dt_rel_diff']:.1e}; small–large pair
{poly['dt_small_large_pair_s']:.3e} s, largest pair {poly['dt_largest_pair_s']:.3e} s). A fast isotropic compression
({poly['steps']} steps) ended at p' = {poly['p_Pa'] / 1e3:.1f} kPa, Z = {poly['Z']:.2f}, max overlap
{poly['max_overlap_ratio']:.2e} d, no instability.

*Liquefied specimen* (p' → 0): the specimen expanded until no contact is left
({liq['expansion_steps']} steps): n_contacts = {liq['n_contacts']}, Z = {liq['Z']:g}, Z_m = {liq['Zm']:g},
sliding/rolling fractions {liq['sliding_fraction']:g}/{liq['rolling_limit_fraction']:g}, fabric max {liq['fabric_abs_max']:g},
stress max |σ| = {liq['stress_abs_max_Pa']:g} Pa, unbalanced-force ratio {liq['unbalanced_force_ratio']:g} (defined as 1 with
no load-bearing network), everything finite; flag_below_zmin → below = {liq['flag_below_zmin']}; a cyclic
strain path with liquefaction_p_Pa = 1 stops '{liq['strain_path_stop']}'. The inertial number at p' = 0
is undefined: verify.inertial raises ({liq['inertial_number_at_p0']}).

*Simple shear to γ = 100 %* (constant volume, linear γ_xy at I = {shear['I_initial']:g} at p'₀,
{shear['steps']} steps, {shear['wall_s']:.1f} s): {shear['flips']} cell flip(s) (final tilt {shear['final_tilt']:.2e}
= γ − flips), max |ΔV/V| = {shear['max_abs_dV_over_V']:.1e}, stress finite (p' grew from {shear['p0_Pa'] / 1e3:.0f} to
{shear['p_end_Pa'] / 1e3:.0f} kPa, q/p' = {shear['q_over_p_end']:.3f}), {shear['neighbor_rebuilds']} neighbour rebuilds.

*Long constant-volume run*: one particle in a periodic cell under a cyclic isochoric path
(pure shear 1 % + γ_xy 1 % + γ_zx 1 % a quarter period apart, 5 Hz), {longcv['steps']:.0e} steps
({longcv['cycles']:.1f} cycles, {longcv['wall_s']:.1f} s): max |ΔV/V| = {longcv['max_abs_dV_over_V']:.1e},
final {longcv['dV_over_V_final']:.1e}, det H drift {longcv['detH_rel_drift']:.1e}. The cell integrator rescales det H
to its target every step, so the 10⁷-step figure is round-off, not accumulated drift.
"""
    plots = {"large_shear": lambda: _plot_shear(curve), "overdamped": lambda: _plot_over(over)}
    return {"figures": figs, "markdown": md, "assertions": asserts, "plots": plots}


def _plot_shear(curve):
    fig = _fig()
    ax = fig.add_subplot(111)
    ax.plot(100 * np.array(curve["gamma"]), curve["q_over_p"], "b-", label="q/p'")
    ax.set_xlabel("γ_xy [%]")
    ax.set_ylabel("q/p'")
    ax2 = ax.twinx()
    ax2.plot(100 * np.array(curve["gamma"]), curve["tilt"], "r--", label="cell tilt H₁₀/H₁₁")
    ax2.set_ylabel("cell tilt (flips at 0.55)")
    ax.grid(alpha=0.3)
    ax.set_title("Constant-volume simple shear to 100 %")
    return fig


def _plot_over(over):
    fig = _fig()
    ax = fig.add_subplot(111)
    N = [r["N"] for r in over]
    ax.semilogy(N, [r["eps_mean"] for r in over], "o-", label="mean ε")
    ax.semilogy(N, [r["eps_max"] for r in over], "^--", label="max over phases")
    ax.semilogy(N, [r["eps_min"] for r in over], "v--", label="min over phases")
    ax.axhline(over[0]["eps_target"], color="k", lw=0.8, label="target 0.05")
    ax.axhline(1.0, color="r", lw=0.8, label="ε = 1")
    ax.set_xlabel("N (Eq. 3.23)")
    ax.set_ylabel("ε")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    ax.set_title("Over-damped contact (ε = 0.05) at coarse N")
    return fig


# ======================================================================================
# speed
# ======================================================================================
@register("speed", description="error against N, wall time and particle count")
def speed(quick=False):
    t0 = time.perf_counter()
    col = SP.collision_speed(K=8 if quick else 16)
    cyc = SP.cycle_error_vs_N("quick" if quick else "full", N_list=(5, 8, 10, 15, 30) if quick else (5, 8, 10, 15, 20, 30, 60),
                              N_ref=60 if quick else 120)
    size = SP.cycle_error_vs_size(sizes=(200, 400) if quick else (1000, 2000, 4000, 8000, 16000),
                                  N_ref=60 if quick else 60)
    cyc.pop("series_ref")
    figs = {"collision": col, "cycle_vs_N": cyc, "cycle_vs_size": size, "run_wall_s": time.perf_counter() - t0}
    r5 = [r for r in cyc["rows"] if r["N"] == 5][0]
    r30 = [r for r in cyc["rows"] if r["N"] == 30][0]
    asserts = [
        assertion("cycle: stress-path error finite at every N", 0.0 if all(math.isfinite(r["err_tau"]) for r in cyc["rows"]) else 1.0, 0.0),
        assertion("cycle: error at N = 30 below the error at N = 5 (τ)", r30["err_tau"] - r5["err_tau"], 0.0,
                  ok=r30["err_tau"] < r5["err_tau"]),
        assertion("cycle: chaotic floor below the N = 30 error (τ)", cyc["chaos_floor_err_tau"], r30["err_tau"],
                  ok=cyc["chaos_floor_err_tau"] < r30["err_tau"]),
        assertion("collision: phase-mean error at N = 15 (ε = 0.3)", [r for r in col if r["N"] == 15][0]["rel_error_mean"], 0.02),
    ]
    ctab = "\n".join(f"| {r['N']} | {100 * r['rel_error_mean']:+.4f} % | {100 * r['rel_error_worst_phase']:.4f} % | "
                     f"{r['contact_steps']:.1f} | {1e3 * r['wall_s_per_collision']:.3f} |" for r in col)
    ytab = "\n".join(f"| {r['N']} | {r['steps']} | {r['err_tau']:.2e} | {r['err_p']:.2e} | {r['wall_s']:.2f} | "
                     f"{r['particle_steps_per_s'] / 1e6:.2f} |" for r in cyc["rows"])
    stab = "\n".join(f"| {r['n']} | {r['err_tau']:.2e} | {r['err_p']:.2e} | {r['wall_s_cycle']:.2f} | "
                     f"{r['us_per_particle_step']:.3f} |" for r in size)
    md = f"""**Speed against error.** *Collisions* (head-on, ε = 0.3, Eq. 3.12 η, mean over phases;
wall time of one collision including the Python loop that watches it):

| N | phase-mean error | worst phase | steps in contact | wall [ms] |
|---|---|---|---|---|
{ctab}

*One constant-volume cycle* of the {cyc['n']}-particle specimen (γ_xy = {cyc['gamma0'] * 100:g} %, fixed physical
frequency, {cyc['steps_per_cycle_at_N15']} steps at N = 15), stress path against a reference at N = {cyc['N_ref']}
(wall {cyc['ref_wall_s']:.1f} s); err_τ = max|τ_N − τ_ref|/max|τ_ref|, err_p = max|p'_N − p'_ref|/p'₀:

| N | steps | err_τ | err_p | wall [s] | 10⁶ particle-steps/s |
|---|---|---|---|---|---|
{ytab}

Fitted orders: τ {cyc['order_tau']:.2f}, p' {cyc['order_p']:.2f}. The reference repeated from positions perturbed
by 10⁻¹² differs by err_τ = {cyc['chaos_floor_err_tau']:.1e} (err_p = {cyc['chaos_floor_err_p']:.1e}): the chaotic floor. The
cycle error is not a clean power of N: contacts open and close at discrete steps, and each such
event carries an error that depends on where in a step it falls.

*Particle count* (fast isotropic specimens, N = 15 against N = {size[0]['N_ref']}):

| particles | err_τ | err_p | wall per cycle [s] | µs per particle-step |
|---|---|---|---|---|
{stab}

`--full` runs 1k–16k particles (specimens made once and cached, ~20 min the first time).
"""
    return {"figures": figs, "markdown": md, "assertions": asserts,
            "plots": {"error_vs_N": lambda: _plot_speed(col, cyc), "error_vs_wall": lambda: _plot_speed_wall(col, cyc, size)}}


def _plot_speed(col, cyc):
    fig = _fig()
    ax = fig.add_subplot(111)
    ax.loglog([r["N"] for r in col], [abs(r["rel_error_mean"]) for r in col], "o-", label="collision ε error (mean)")
    ax.loglog([r["N"] for r in col], [r["rel_error_worst_phase"] for r in col], "x--", label="collision ε error (worst phase)")
    ax.loglog([r["N"] for r in cyc["rows"]], [r["err_tau"] for r in cyc["rows"]], "s-", label="cycle τ_xy path error")
    ax.loglog([r["N"] for r in cyc["rows"]], [r["err_p"] for r in cyc["rows"]], "d-", label="cycle p' path error")
    ax.axhline(cyc["chaos_floor_err_tau"], color="0.5", lw=0.8, ls=":", label="chaotic floor (τ)")
    ax.set_xlabel("N (Eq. 3.23)")
    ax.set_ylabel("relative error")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title("Error against N")
    return fig


def _plot_speed_wall(col, cyc, size):
    fig = _fig()
    ax = fig.add_subplot(121)
    ax.loglog([r["wall_s_per_collision"] for r in col], [abs(r["rel_error_mean"]) for r in col], "o-", label="collision")
    ax.loglog([r["wall_s"] for r in cyc["rows"]], [r["err_tau"] for r in cyc["rows"]], "s-", label="cycle τ")
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("relative error")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    ax2 = fig.add_subplot(122)
    ax2.loglog([r["n"] for r in size], [r["wall_s_cycle"] for r in size], "o-", label="wall per cycle")
    ax2.set_xlabel("particles")
    ax2.set_ylabel("wall time per cycle [s]")
    ax2.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig
