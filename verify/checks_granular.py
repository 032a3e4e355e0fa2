"""Engine checks, granular: the inertial-number sweep, the isostatic bounds measured, and the cross-engine check against YADE."""
from __future__ import annotations

import math
import time

import numpy as np

from . import engine_common as ec
from .registry import assertion, register
from . import crossengine as X
from . import granular as G
from .check_helpers import _fig, _fmt


@register("inertial", part="sweep", description="rate sweep of undrained monotonic simple shear")
def inertial_sweep(quick=False):
    t0 = time.perf_counter()
    rows, summ = G.inertial_sweep("quick" if quick else "full", G.I_QUICK if quick else G.I_FULL)
    low = rows[:2]
    spread_low = abs(low[0]["q_over_p"] / low[1]["q_over_p"] - 1.0) if len(low) == 2 else 0.0
    figs = {"sweep_rows": rows, "sweep_summary": summ, "I_rate_independent_up_to": summ["I_rate_independent_up_to"],
            "I_at_p_end_rate_independent_up_to": summ["I_at_p_end_rate_independent_up_to"],
            "sweep_wall_s": time.perf_counter() - t0}
    asserts = [
        assertion("q/p' at 5 %: two slowest rates agree (relative)", spread_low, 0.02),
        assertion("all q/p' finite", 0.0 if all(math.isfinite(r["q_over_p"]) for r in rows) else 1.0, 0.0),
        assertion("rate-independent at least up to I = 1e-3 (at the initial p')",
                  summ["I_rate_independent_up_to"] or 0.0, 1e-3, ok=(summ["I_rate_independent_up_to"] or 0.0) >= 1e-3),
    ]
    tab = "\n".join(f"| {r['I_initial_p']:.0e} | {r['rate_per_s']:.4g} | {r['I_at_p_end']:.2e} | {r['q_over_p']:.4f} | "
                    f"{100 * r['rel_dev_from_plateau']:+.2f} % | {r['p_end_Pa'] / 1e3:.1f} | "
                    f"{100 * r['p_rel_dev_from_plateau']:+.2f} % | {r['Z_end']:.3f} | {r['steps']} | {r['wall_s']:.1f} |"
                    for r in rows)
    sp = summ["specimen"]
    md = f"""**Inertial-number sweep.** A dense periodic specimen ({sp.get('n')} spheres, d = 1.8 mm,
{sp.get('procedure')}, e = {_fmt(sp.get('e'), '.3f')}, p'₀ = {summ['p0_Pa'] / 1e3:.1f} kPa, μ = 0.5, μ_r = 0.3) is
sheared at constant volume, γ_xy growing linearly at γ̇, from the same state each time, to
γ = 5 %. I = γ̇·d·√(ρ/p') (Eq. 3.32) at the initial p' sets γ̇; the undrained dense specimen
dilates against the constant volume, so p' grows about tenfold by 5 % and I at the measuring
point (given too) is smaller. q/p' and p' are averaged over γ = 4.5–5 %. Rate-independent =
both within {100 * summ['tolerance_rel']:.0f} % of the mean of the two slowest rates.

| I (p'₀) | γ̇ [1/s] | I (p' at 5 %) | q/p' | vs plateau | p' at 5 % [kPa] | vs plateau | Z | steps | wall [s] |
|---|---|---|---|---|---|---|---|---|---|
{tab}

Rate-independent up to I = {_fmt(summ['I_rate_independent_up_to'], '.0e')} at p'₀
(I = {_fmt(summ['I_at_p_end_rate_independent_up_to'], '.2e')} at the measuring p'); first rate-dependent point
I = {_fmt(summ['I_first_rate_dependent'], '.0e')} (I = {_fmt(summ['I_at_p_end_first_rate_dependent'], '.2e')} at the
measuring p'). p' reacts to the rate before q/p' does. The usual quasi-static criterion I < 10⁻³
(and the thesis's 2.5·10⁻³) lies well inside the plateau. The quick run starts at I = 3·10⁻³;
`--full` (500 particles, make_specimen) runs I = 10⁻⁵ … 1 (about 8·10⁶ steps at 10⁻⁵).
"""
    return {"figures": figs, "markdown": md, "assertions": asserts, "plots": {"sweep": lambda: _plot_inertial(rows)}}


def _plot_inertial(rows):
    fig = _fig()
    ax = fig.add_subplot(121)
    ax.semilogx([r["I_initial_p"] for r in rows], [r["q_over_p"] for r in rows], "o-", label="vs I at p'₀")
    ax.semilogx([r["I_at_p_end"] for r in rows], [r["q_over_p"] for r in rows], "s--", label="vs I at p'(5 %)")
    ax.axvline(1e-3, color="0.6", lw=0.8)
    ax.set_xlabel("inertial number I")
    ax.set_ylabel("q/p' at γ = 5 %")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax2 = fig.add_subplot(122)
    for r in rows:
        ax2.plot(100 * np.array(r["curve_gamma"]), r["curve_q_over_p"], lw=1, label=f"I = {r['I_initial_p']:.0e}")
    ax2.set_xlabel("γ_xy [%]")
    ax2.set_ylabel("q/p'")
    ax2.legend(fontsize=6)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig


# ======================================================================================
# isostatic (measured)
# ======================================================================================
@register("isostatic", part="measured", description="Z, Z_m of jammed packings vs Z_min")
def isostatic_measured(quick=False):
    rows, wall = G.isostatic_measured(quick)
    r0, r1, r2 = rows
    figs = {"measured": rows, "measured_wall_s": wall}
    asserts = [
        assertion("μ = 0: Z_m vs 6 (relative)", r0["Zm"] / 6.0 - 1.0, 0.05),
        assertion("μ = 0.5, no rolling resistance: Z_m ≥ 12/(3 − 2f_s) (margin)", r1["Zm"] - r1["zmin_applicable"], 0.0,
                  ok=r1["Zm"] >= 0.97 * r1["zmin_applicable"]),
        assertion("μ = 0.5, μ_r = 0.35: Z_m ≥ 12/(5 − 2f_s − 2f_r) (margin)", r2["Zm"] - r2["zmin_applicable"], 0.0,
                  ok=r2["Zm"] >= 0.97 * r2["zmin_applicable"]),
        assertion("packings converged (servo)", 0.0 if all(r["converged"] for r in rows) else 1.0, 0.0),
    ]
    tab = "\n".join(
        f"| {r['mu']:g} | {r['mu_r']:g} | {r['phi']:.4f} | {r['p_Pa'] / 1e3:.1f} | {r['mean_overlap_ratio']:.1e} | "
        f"{r['Z']:.3f} | {r['Zm']:.3f} | {r['n0']}/{r['n1']} | {r['fs']:.3f} | {r['fr']:.3f} | "
        f"{r['zmin_thesis_measured_fractions']:.3f} | {r['zmin_applicable']:.3f} | "
        f"{_fmt(r['zmin_count_with_twisting'], '.3f')} | {'**yes**' if r['below_zmin'] else 'no'} |" for r in rows)
    md = f"""**Measured coordination of jammed packings.** {rows[0]['n']} equal spheres (d = 1.8 mm,
E = 1 GPa) from a random cloud, compressed isotropically by the stress servo (local damping 0.3,
fast relaxation) at the friction of the test to p' = {rows[0]['p_target_Pa'] / 1e3:g} kPa
(p'/E = {rows[0]['p_target_Pa'] / ec.E_PA:.0e}, mean overlap ~10⁻⁵–10⁻⁴ d: close to jamming) and
held until the unbalanced-force ratio is below 2·10⁻³. Z = 2N_c/N_p, Z_m = (2N_c − N_p¹)/(N_p − N_p¹ − N_p⁰)
(Eq. 4.22); f_s, f_r are the sliding and rolling-limit fractions the engine reports.

| μ | μ_r | φ | p' [kPa] | mean s/d | Z | Z_m | N⁰/N¹ | f_s | f_r | thesis Z_min (f_s, f_r) | applicable Z_min | count with twisting | below? |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
{tab}

Reading (docs/verify_theory.md §4): the thesis formula is a count with two moment unknowns per
contact and two unknowns lost per mobilised contact. For frictionless spheres (μ = 0; the engine
then counts every contact as sliding) it does not apply: the bound is 6 (central forces), and
Z_m reaches it, as isostaticity predicts near jamming. Without rolling resistance a contact
carries no moment, i.e. f_r = 1 in the formula: 12/(3 − 2f_s) → 4 at f_s = 0; with μ = 0.5 the
packing is hyperstatic above it. With rolling (and twisting) resistance the formula gives 2.4
at f_s = f_r = 0 (the count with the twisting moment, which the thesis law resists, gives 2.0);
the packing at μ_r = 0.35 sits well above both: finite friction keeps it hyperstatic, and
{r2['n0']} of its {r2['n']} particles carry no contact. `flag_below_zmin(sim)` returns these numbers for any
simulation (with no contacts at all: Z = Z_m = 0, flagged below).
"""
    return {"figures": figs, "markdown": md, "assertions": asserts, "plots": {"Z": lambda: _plot_iso(rows)}}


def _plot_iso(rows):
    fig = _fig()
    ax = fig.add_subplot(111)
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [r["Zm"] for r in rows], 0.35, label="Z_m measured")
    ax.bar(x + 0.2, [r["Z"] for r in rows], 0.35, label="Z measured", alpha=0.6)
    ax.plot(x, [r["zmin_applicable"] for r in rows], "k_", ms=30, mew=2, label="applicable Z_min")
    ax.plot(x, [r["zmin_thesis_measured_fractions"] for r in rows], "r_", ms=30, mew=2, label="thesis 12/(5−2f_s−2f_r)")
    ax.set_xticks(x)
    ax.set_xticklabels([f"μ={r['mu']:g}, μr={r['mu_r']:g}" for r in rows])
    ax.set_ylabel("coordination number")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    ax.set_title("Jammed packings against the isostatic bound")
    return fig


# ======================================================================================
# crossengine
# ======================================================================================
@register("crossengine", description="engine_ext against YADE (CohFrictMat): one step and one cycle")
def crossengine(quick=False):
    if not X.yade_available():
        return {"figures": {"status_yade": "not available: yade is not installed"},
                "markdown": "**Cross-engine check**: not available — `yade` is not installed.", "assertions": []}
    kind = "quick" if quick else "full"
    t0 = time.perf_counter()
    fs = X.first_step(kind)
    spc = 6000 if quick else 40000
    cyc = X.shear_cycle(kind, steps_per_cycle=spc, records=30 if quick else 200)
    dec = X.decomposition(kind, steps_per_cycle=spc, n_cycles=0.2, records=30 if quick else 200)
    figs = {"first_step_max_rel_force_diff": fs["first_step_max_rel_force_diff"], "first_step": fs,
            "cycle_max_rel_deviatoric_stress_diff": cyc["cycle_max_rel_deviatoric_stress_diff"],
            "cycle": cyc, "decomposition": dec, "status_yade": "ok", "run_wall_s": time.perf_counter() - t0}
    d = {r["variant"]: r for r in dec}
    asserts = [
        assertion("first step: max per-contact |ΔF|/|F|", fs["first_step_max_rel_force_diff"], 1e-6),
        assertion("first step: same contact set (engine-only + YADE-only)", fs["only_engine"] + fs["only_yade"], 0),
        assertion("first step: moment difference after the R_r (contact point) correction", fs["max_moment_diff_after_Rr_correction"], 1e-9),
        assertion("relaxation without rolling resistance: max relative deviatoric difference "
                  "(≤ 1e-6 or ≤ the engine's own divergence from a 1e-12 perturbation)",
                  d["relax, no rolling resistance"]["max_rel_deviatoric_diff"],
                  max(1e-6, d["relax, no rolling resistance"]["perturbed_engine_max_rel_deviatoric_diff"])),
        assertion("cycle: volume constant in the engine", cyc["volume_rel_change_engine"], 1e-12),
        assertion("cycle: deviatoric stress difference bounded (< 50 %)", cyc["cycle_max_rel_deviatoric_stress_diff"], 0.5),
    ]
    dtab = "\n".join(f"| {r['variant']} | {r['steps']} | {r['diff_after_first_record']:.2e} | {r['max_rel_deviatoric_diff']:.2e} | "
                     f"{r['perturbed_engine_max_rel_deviatoric_diff']:.2e} | {r['max_abs_Z_diff']:.3f} |" for r in dec)
    md = f"""**engine_ext against YADE.** Both engines run the same {kind} specimen
({cyc.get('records_compared')} records compared, p'₀ = {cyc['p0_Pa'] / 1e3:.1f} kPa) with the thesis law and no
damping: restitution 1 (η = 0) in engine_ext, CohFrictMat (which has no dashpot) in YADE with
poisson = r_k = 1, alphaKr = 0.25, etaRoll = μ_r/2 = 0.15, μ = 0.5, NewtonIntegrator damping 0,
dt = {fs['dt_s']:.4e} s (Eq. 3.23, N = 15), k_n = {fs['engine_kn_N_per_m']:.4g} N/m on both sides.

*One step* from identical positions, velocities and spins (the specimen's plus seeded random
velocities ~1 mm/s and spins ~1 rad/s; no contact history on either side), zero velocity gradient:
{fs['n_common']} contacts on both sides ({fs['only_engine']} only in engine_ext, {fs['only_yade']} only in YADE).

| quantity | max difference |
|---|---|
| total contact force, per contact |ΔF|/|F| (`first_step_max_rel_force_diff`) | {fs['first_step_max_rel_force_diff']:.2e} |
| normal force, per contact | {fs['max_rel_normal_force_diff']:.2e} |
| tangential force / largest tangential force | {fs['max_tangential_force_diff_over_max_tangential']:.2e} |
| rolling + twisting moment / largest moment | {fs['max_moment_diff_over_max_moment']:.2e} |
| the same after scaling YADE's k_r by (R_r,engine/R_r,YADE)² | {fs['max_moment_diff_after_Rr_correction']:.2e} |

Forces agree to round-off (the residual 10⁻¹¹ is the overlap of the lightest contacts computed
from positions of magnitude 10⁻³ m). The moments differ by the rolling radius: engine_ext uses
the contact-point lever arms |r_i| = R_i − s/2 in Eq. 3.18, YADE's k_r = alphaKr·R₁R₂·k_s uses
the radii, a relative difference ≈ s/R (max overlap s/d = {fs['max_overlap_ratio']:.1e} here); with that
factor the moments agree to round-off too.

*One constant-volume cycle* γ_xy = {cyc['gamma0'] * 100:g} % · sin(2πft), f = {cyc['frequency_hz']:.1f} Hz
({spc} steps): `cycle_max_rel_deviatoric_stress_diff` = max_t |s_engine − s_YADE| / max_t |s_YADE| =
{cyc['cycle_max_rel_deviatoric_stress_diff']:.3f} ({cyc['cycle_max_deviatoric_diff_over_p0']:.3f} of p'₀); mean stress
{cyc['cycle_max_rel_mean_stress_diff']:.3f} of p'₀; Z differs by at most {cyc['cycle_max_abs_Z_diff']:.3f}. The same
engine run from positions perturbed by 10⁻¹² (relative) departs from itself by
{cyc['perturbed_engine_max_rel_deviatoric_diff']:.3f}: the start is far from equilibrium (both engines
start without the specimen's contact history, Z falls from ~4.9 to ~3.9 in the first few hundred
steps), so any difference is amplified chaotically. Volume change over the cycle: engine
{cyc['volume_rel_change_engine']:.1e}, YADE {cyc['volume_rel_change_yade']:.1e}.

*By cause* (short runs from the same start, 20 % of the cycle; "first record" = after {spc // (30 if quick else 200)} steps):

| variant | steps | diff. after first record | max diff. | engine vs perturbed engine | max ΔZ |
|---|---|---|---|---|---|
{dtab}

* *History rotation and the tangential law*: relaxing without rolling resistance the two engines
  stay within round-off ({d['relax, no rolling resistance']['max_rel_deviatoric_diff']:.1e}) for thousands of steps although
  contacts turn and slide: the carried tangential force (engine: exact Rodrigues rotation plus
  twist; YADE: its ScGeom rotation) does not separate them at these rotation rates.
* *Contact point definition and the moment cap*: with rolling resistance the difference appears
  at once ({d['relax, rolling resistance']['max_rel_deviatoric_diff']:.1e}); without the twisting part it is
  {d['relax, rolling, no twisting part']['max_rel_deviatoric_diff']:.1e}. The remainder is the rolling radius
  (engine R_r from the contact-point lever arms R − s/2, YADE from the radii: s/R in the moments,
  the first-step table); the larger part goes with the twisting moment, which YADE stiffens and
  caps separately from the bending moment ('split': each at μ_r R/2 F_n) while the thesis law
  caps the vector sum of both.
* *Affine spin*: with the cell sheared the difference appears from the first records even
  without rolling resistance ({d['shear, no rolling resistance']['diff_after_first_record']:.1e} after {spc // (30 if quick else 200)} steps), while the
  perturbed engine is still identical to itself: it is systematic, not chaos. YADE's
  NewtonIntegrator adds the spin of every change of velGrad (γ̇/2 about z) to every particle's
  angVel; engine_ext's spins come from torques only. With that spin taken off in YADE the two
  agree to the floor, and the cell and affine-velocity schedules turn out to be the same (part
  `trace`, verify/crossengine_trace.py, which traces the cycle's difference to the twisting cap).
"""
    return {"figures": figs, "markdown": md, "assertions": asserts, "plots": {"cycle": lambda: _plot_cycle(cyc)}}


def _plot_cycle(cyc):
    s = cyc["series"]
    fig = _fig()
    ax = fig.add_subplot(211)
    ax.plot(s["step"], np.array(s["tau_xy_engine_Pa"]) / 1e3, "b-", label="engine_ext τ_xy")
    ax.plot(s["step"], np.array(s["tau_xy_yade_Pa"]) / 1e3, "r--", label="YADE τ_xy")
    ax.plot(s["step"], np.array(s["p_engine_Pa"]) / 1e3, "b:", label="engine_ext p'")
    ax.plot(s["step"], np.array(s["p_yade_Pa"]) / 1e3, "r:", label="YADE p'")
    ax.set_ylabel("stress [kPa]")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax2 = fig.add_subplot(212)
    ax2.semilogy(s["step"], np.maximum(s["rel_dev_diff"], 1e-16), "k-", label="engine vs YADE")
    ax2.semilogy(s["step"], np.maximum(s["rel_dev_diff_perturbed"], 1e-16), "g--", label="engine vs perturbed engine")
    ax2.set_xlabel("step")
    ax2.set_ylabel("|Δs|/max|s|")
    ax2.legend(fontsize=7)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return fig


# ======================================================================================
# hardcases
# ======================================================================================
