"""Engine-dependent checks of the verification suite (engine_ext, and YADE where present).

Registered in verify.registry (imported by it as an optional module):

| check / part            | module                 | what                                              |
|-------------------------|------------------------|---------------------------------------------------|
| restitution / simulated | verify.collisions      | simulated collisions, order, calibrated damping   |
| timestep / empirical    | verify.stability       | bisection on dt vs the analytic leapfrog limits   |
| inertial / sweep        | verify.granular        | rate sweep of undrained monotonic simple shear    |
| isostatic / measured    | verify.granular        | Z, Z_m of jammed packings vs Z_min                |
| crossengine             | verify.crossengine     | engine_ext vs YADE: one step and one shear cycle  |
| hardcases               | verify.hardcases       | extreme parameters, liquefied state, large shear  |
| speed                   | verify.speed           | error against N, wall time, particle count        |

`quick=True` keeps every check to seconds or tens of seconds (specimens are made once and
cached under /tmp/dem_verify_cache, or $DEM_VERIFY_CACHE); `quick=False` is the size of the
report (see docs/verify_engine.md for the run times).  Also exports `flag_below_zmin(sim)`.
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import engine_common as ec
from .registry import assertion, register

ec.ee()  # fail at import (-> "not available: ...") when the engine is not built

from . import collisions as C  # noqa: E402
from . import crossengine as X  # noqa: E402
from . import granular as G  # noqa: E402
from . import hardcases as HC  # noqa: E402
from . import speed as SP  # noqa: E402
from . import stability as ST  # noqa: E402
from .granular import flag_below_zmin  # noqa: E402,F401  (public helper of the suite)

__all__ = ["flag_below_zmin"]


def _fmt(x, spec=".4g"):
    if x is None:
        return "—"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return format(x, spec)


def _fig():
    from matplotlib.figure import Figure
    return Figure(figsize=(6.4, 4.2))


# ======================================================================================
# restitution (simulated)
# ======================================================================================
def _yade_rows(quick):
    if not X.yade_available():
        return [], "not available: yade is not installed"
    try:
        from .yade_collisions import run_collision_table
        configs = (("pp_equal", "pp_ratio8_radius", "wall_massfix", "pp_equal_oblique30") if quick else
                   ("pp_equal", "pp_ratio8_radius", "pp_ratio1000_density", "wall", "wall_massfix",
                    "pp_equal_oblique30", "pp_equal_oblique60", "wall_massfix_oblique30"))
        dt_defs = (("eq3.23", 15), ("eq3.23", 30), ("eq3.23", 100)) if quick else \
            (("eq3.23", 15), ("eq3.23", 30), ("eq3.23", 100), ("tc/N", 15), ("tc/N", 100))
        res = run_collision_table(en_list=C.EPS_TABLE, configs=configs, dt_defs=dt_defs, timeout_s=600)
    except Exception as exc:  # the YADE side is another worker's script: report, do not fail
        return [], f"not available: verify/yade_collisions.py failed ({exc.__class__.__name__}: {str(exc)[:300]})"
    rows = []
    for r in res["rows"]:
        if r["dt_def"] != "eq3.23":
            N_eq = r["N"] * 0.5  # dt = t_c/N = pi sqrt(m*/k)/N = Eq. 3.23 with N/2
        else:
            N_eq = r["N"]
        rows.append({"eps_target": r["en_target"], "eta": r.get("eta_true_mstar"), "eps_measured": r["en_measured"],
                     "N": N_eq, "case": f"yade_viscelmat_{r['config']}", "calibrated": False,
                     "rel_error": r["rel_error"], "eps_min": r["en_min"], "eps_max": r["en_max"],
                     "source": f"YADE {res.get('yade_version', '?')} ViscElMat, dt_def {r['dt_def']} N={r['N']}",
                     "eps_continuous_yade_cn": r.get("en_continuous_yade_cn")})
    return rows, "ok"


@register("restitution", part="simulated", description="simulated collisions on engine_ext (and YADE)")
def restitution_simulated(quick=False):
    t0 = time.perf_counter()
    K = 4 if quick else 8
    cases = C.QUICK_CASES if quick else tuple(C.CASES)
    rows, calib = C.restitution_table(cases=cases, K=K)
    for r in rows:
        r["source"] = "engine_ext"
    sweep = C.order_sweep(eps_list=(0.3, 0.9) if quick else (0.05, 0.3, 0.9, 0.99), K=8 if quick else 16)
    rnd = []
    for N in (15, 100):
        for cal in (False, True):
            eta = calib[(0.3, N)] if cal else None
            r = C.random_phase_stats(0.3, N, eta=eta, M=16 if quick else 64)
            rnd.append(dict(r, eps_target=0.3, N=N, calibrated=cal))
    yrows, ystat = _yade_rows(quick)
    calib_rows = []
    e = ec.ee()
    for (eps, N), eta in sorted(calib.items()):
        eta0 = e.damping_ratio_from_restitution(eps)
        calib_rows.append({"eps_target": eps, "N": N, "eta_eq312": eta0, "eta_calibrated": eta,
                           "eta_ratio": eta / eta0 if eta0 else 1.0})

    def pick(case, N, cal):
        return [r for r in rows if r["case"] == case and r["N"] == N and r["calibrated"] == cal]
    cal15 = pick("head_on_equal", 15, True)
    plain100 = pick("head_on_equal", 100, False)
    err_cal15 = max(abs(r["rel_error"]) for r in cal15)
    err_plain100 = max(abs(r["rel_error"]) for r in plain100)
    err_plain15 = max(abs(r["rel_error"]) for r in pick("head_on_equal", 15, False))
    transfer15 = max(abs(r["rel_error"]) for r in rows if r["N"] == 15 and r["calibrated"])
    orders = {k: v["order_mean"] for k, v in sweep["fits"].items()}
    min_order = min(orders.values())
    bounded = all(0.0 <= r["eps_min"] and r["eps_max"] <= 1.0 for r in rows)
    figs = {
        "rows": rows + yrows,
        "calibration": calib_rows,
        "order_sweep": sweep,
        "observed_order": min_order,
        "observed_order_by_eps": orders,
        "random_phase": rnd,
        "yade_status": ystat,
        "max_rel_error_calibrated_head_on_N15": err_cal15,
        "max_rel_error_plain_head_on_N15": err_plain15,
        "max_rel_error_plain_head_on_N100": err_plain100,
        "max_rel_error_calibrated_any_case_N15": transfer15,
        "simulated_phases": K,
        "simulated_definition": ("eps = (v_rel.n_last)_after / -(v_rel.n_first)_before, after the force is back to "
                                 "zero and the bodies separated; N of Eq. 3.23 for the colliding contact, "
                                 "dt = pi/(2N) sqrt(m*/k_n); mean over K start phases within a step"),
        "simulated_wall_s": time.perf_counter() - t0,
    }
    asserts = [
        assertion("calibrated η, head-on equal, N = 15: max |ε/ε_target − 1| over ε", err_cal15, 0.005),
        assertion("plain Eq. 3.12 η, head-on equal, N = 100: max |ε/ε_target − 1|", err_plain100, 0.015),
        assertion("observed order of the phase-mean ε error (N 8…100), smallest over ε", min_order, 1.5,
                  ok=min_order > 1.5),
        assertion("head-on calibration carried to every case at N = 15: max |ε/ε_target − 1|", transfer15, 0.01),
        assertion("every simulated ε (N ≥ 15, all phases) in [0, 1]", 0.0 if bounded else 1.0, 0.0),
    ]
    # markdown
    lines = []
    for eps in C.EPS_TABLE:
        cells = []
        for N in (15, 100):
            p = pick("head_on_equal", N, False)
            c = pick("head_on_equal", N, True)
            p = [r for r in p if r["eps_target"] == eps][0]
            c = [r for r in c if r["eps_target"] == eps][0]
            cells += [f"{p['eta']:.5f}", f"{p['eps_measured']:.5f}", f"{100 * p['rel_error']:+.3f} %",
                      f"{c['eta']:.5f}", f"{c['eps_measured']:.5f}", f"{100 * c['rel_error']:+.4f} %"]
        lines.append(f"| {eps} | " + " | ".join(cells) + " |")
    case_lines = []
    for case in cases:
        for N in C.N_TABLE:
            pr = [r for r in pick(case, N, False)]
            cr = [r for r in pick(case, N, True)]
            case_lines.append(f"| {case} | {N} | {100 * max(abs(r['rel_error']) for r in pr):.3f} % | "
                              f"{100 * max(abs(r['rel_error']) for r in cr):.4f} % | "
                              f"{100 * max(max(abs(r['eps_min'] / r['eps_target'] - 1), abs(r['eps_max'] / r['eps_target'] - 1)) for r in pr):.3f} % |")
    sweep_lines = []
    for eps, fit in sweep["fits"].items():
        sweep_lines.append(f"| {eps} | {fit['order_mean']:.3f} | {fit['order_worst_phase']:.3f} | "
                           f"{fit['C_mean']:.3g} |")
    rnd_lines = [f"| {r['N']} | {'calibrated' if r['calibrated'] else 'Eq. 3.12'} | {r['M']} | {r['eps_mean']:.5f} | "
                 f"{r['eps_std']:.2e} | {100 * r['rel_error_max']:.3f} % |" for r in rnd]
    ymd = ""
    if yrows:
        ysel = [r for r in yrows if r["case"] in ("yade_viscelmat_pp_equal", "yade_viscelmat_wall_massfix")]
        ymd = ("\n\nYADE ViscElMat (verify/yade_collisions.py, its own ε definition, mean over 4 phases; "
               "N converted to Eq. 3.23's):\n\n| case | ε target | N | ε measured | error | ε of YADE's c_n (continuous) |\n"
               "|---|---|---|---|---|---|\n" +
               "\n".join(f"| {r['case'][15:]} | {r['eps_target']} | {r['N']:g} | {r['eps_measured']:.5f} | "
                         f"{100 * r['rel_error']:+.3f} % | {_fmt(r.get('eps_continuous_yade_cn'), '.5f')} |"
                         for r in ysel if r["N"] in (15, 100)))
    else:
        ymd = f"\n\nYADE ViscElMat rows: {ystat}."
    md = f"""**Simulated restitution (engine_ext).** Two bodies collide at 0.1 m/s with no other
force; the measured restitution is the ratio of the normal relative speeds after and before
the contact (after the force is back to zero, Eq. 3.6, and the bodies have separated). N is
that of Eq. 3.23 for the colliding contact itself (dt = π/(2N)·√(m*/k_n), about 2N steps per
undamped contact). Each value is the mean over {K} start phases within a step (initial gap
(1 + phase)·v·dt). "Plain" uses η from Eq. 3.12; "calibrated" uses the η found by Brent's
method so that the simulated head-on equal-sphere collision restitutes the target at that N.

Head-on equal spheres, N = 15 and N = 100:

| ε target | η Eq. 3.12 | ε (N=15) | error | η calibrated | ε | error | η Eq. 3.12 | ε (N=100) | error | η calibrated | ε | error |
|---|---|---|---|---|---|---|---|---|---|---|---|---|
{chr(10).join(lines)}

The linear law is scale-free: m*, k_n and η enter the discrete contact only through
ω₀Δt = π/(2N) and η, so unequal masses (1:8, 1:1000 by radius), a wall (m* = m) and oblique
impacts give the head-on values (oblique ones differ in the 5th digit: the normal turns during
the contact), and the head-on calibration carries over to all of them.
Worst case over ε per case (plain / calibrated / worst single phase, plain):

| case | N | plain | calibrated | worst phase |
|---|---|---|---|---|
{chr(10).join(case_lines)}

**Order of accuracy** (head-on, N = {C.N_SWEEP[0]}…{C.N_SWEEP[-1]}, least squares of log|error| on N = 8…100):

| ε | order of the phase-mean error | order of the worst phase | C in error ≈ C N^-p |
|---|---|---|---|
{chr(10).join(sweep_lines)}

Random contact start phase (uniform in a step), ε = 0.3:

| N | η | samples | mean ε | std | max error |
|---|---|---|---|---|---|
{chr(10).join(rnd_lines)}{ymd}
"""
    plots = {"error_vs_N": lambda: _plot_rest_order(sweep), "table": lambda: _plot_rest_table(rows)}
    return {"figures": figs, "markdown": md, "assertions": asserts, "plots": plots}


def _plot_rest_order(sweep):
    fig = _fig()
    ax = fig.add_subplot(111)
    for eps in sorted({r["eps_target"] for r in sweep["rows"]}):
        rr = [r for r in sweep["rows"] if r["eps_target"] == eps]
        N = [r["N"] for r in rr]
        ax.loglog(N, [abs(r["rel_error_mean"]) for r in rr], "o-", label=f"ε = {eps}: phase mean")
        ax.loglog(N, [r["rel_error_worst_phase"] for r in rr], "x--", label=f"ε = {eps}: worst phase")
    N = np.array([2, 100.0])
    ax.loglog(N, 2.0 * N ** -2.0, "k:", label="∝ N⁻²")
    ax.set_xlabel("N (Eq. 3.23)")
    ax.set_ylabel("|ε_sim/ε − 1|")
    ax.set_title("Restitution error of a head-on collision (plain Eq. 3.12 η)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return fig


def _plot_rest_table(rows):
    fig = _fig()
    ax = fig.add_subplot(111)
    for N, mk in ((15, "o"), (30, "s"), (100, "^")):
        for cal, ls in ((False, "-"), (True, "--")):
            rr = [r for r in rows if r["case"] == "head_on_equal" and r["N"] == N and r["calibrated"] == cal]
            ax.semilogy([r["eps_target"] for r in rr], [max(abs(r["rel_error"]), 1e-9) for r in rr], mk + ls,
                        label=f"N = {N}, {'calibrated' if cal else 'Eq. 3.12'}")
    ax.set_xlabel("target ε")
    ax.set_ylabel("|ε_sim/ε − 1|")
    ax.set_title("Head-on equal spheres: plain and calibrated damping")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return fig


# ======================================================================================
# timestep (empirical)
# ======================================================================================
@register("timestep", part="empirical", description="stability limit by bisection on dt")
def timestep_empirical(quick=False):
    t0 = time.perf_counter()
    rows, _ = ST.stability_table(quick)
    drift = ST.energy_drift(periods=40 if quick else 200)
    eps_rows = []
    for eps, eta in ((1.0, 0.0), (0.3, None)):
        for N in (2, 3, 4, 6, 8, 15, 30, 60, 100):
            m = C.measure("head_on_equal", eps, N, eta=eta, K=8)
            eps_rows.append({"eps_target": eps, "N": N, "rel_error_mean": m["eps_mean"] / eps - 1.0,
                             "rel_error_worst_phase": max(abs(m["eps_min"] / eps - 1), abs(m["eps_max"] / eps - 1)),
                             "energy_error_mean": 1.0 - (m["eps_mean"] / eps) ** 2})
    e = ec.ee()
    pair = [{"eps": eps, "eta": e.damping_ratio_from_restitution(eps),
             "N_crit_pair": ST.pair_N_crit(e.damping_ratio_from_restitution(eps))} for eps in C.EPS_TABLE]
    ncrit = {f"{r['mode']}_eta{r['eta']}_rolling{int(r['rolling'])}_rk{r['r_k']:g}": r["N_crit_measured"] for r in rows}
    r0 = rows[0]
    worst = max(abs(r["rel_diff"]) for r in rows)
    shadow = max(r["max_rel_error_shadow"] for r in drift)
    cent = max(abs(r["max_rel_error_centred"] / r["leapfrog_bound_centred"] - 1.0) for r in drift if r["omega_dt"] < 1.5)
    figs = {"stability_limits": rows, "N_crit": ncrit, "N_crit_pair_by_eps": pair, "energy_drift": drift,
            "restitution_vs_N": eps_rows, "N_crit_normal_undamped": r0["N_crit_measured"],
            "empirical_wall_s": time.perf_counter() - t0}
    asserts = [
        assertion("normal mode, η = 0: measured dt_crit vs ω·dt = 2 (relative)", r0["rel_diff"], 0.10),
        assertion("every mode and η: measured vs analytic dt_crit (relative, worst)", worst, 0.02),
        assertion("undamped chain: shadow energy ½m v₋·v₊ + V conserved (max relative change)", shadow, 1e-5),
        assertion("centred energy error vs the leapfrog bound (ω dt)²/4/(1−(ω dt)²/4) (relative, worst)", cent, 0.05),
    ]
    lim = "\n".join(
        f"| {r['mode']} | {r['eta']:g} | {'yes' if r['rolling'] else 'no'} | {r['r_k']:g} | {r['omega_over_omega0']:.4f} | "
        f"{r['limiting_mode_analytic']} | {r['a_crit_analytic']:.4f} | {r['a_crit_measured']:.4f} | "
        f"{100 * r['rel_diff']:+.2f} % | {r['N_crit_analytic']:.3f} | {r['N_crit_measured']:.3f} |" for r in rows)
    dr = "\n".join(f"| {r['N']} | {r['omega_dt']:.4f} | {r['max_rel_error_centred']:.3e} | {r['leapfrog_bound_centred']:.3e} | "
                   f"{r['drift_per_period_centred']:+.1e} | {r['max_rel_error_shadow']:.1e} |" for r in drift)
    er = "\n".join(f"| {r['N']} | {100 * a['rel_error_mean']:+.4f} % | {100 * a['rel_error_worst_phase']:.4f} % | "
                   f"{100 * r['rel_error_mean']:+.4f} % | {100 * r['rel_error_worst_phase']:.4f} % |"
                   for a, r in zip([x for x in eps_rows if x["eps_target"] == 1.0], [x for x in eps_rows if x["eps_target"] == 0.3]))
    pr = ", ".join(f"ε = {p['eps']}: {p['N_crit_pair']:.2f}" for p in pair)
    md = f"""**Empirical stability limit.** The test body is a preloaded periodic chain of 4 spheres
(d = 1.8 mm, overlap 10⁻³ d on every contact, so the force never vanishes; a cell must be at
least three neighbour cut-offs wide, which rules out a 2-sphere cell). Its alternating mode is
the two-sphere (pair) mode repeated, ω = √2·ω₀ with ω₀ = √(k_n/m*) the pair frequency of
Eq. 3.23 and modal damping ratio ζ = √2·η. The tangential–rotational block (y, θ_z; r_k = 1)
has its fastest mode at ω = √5·ω₀ (all spheres spinning alike), the twisting mode (the rolling
spring alone) ω = √(4k_r/I). A small velocity in one mode is given; a run is unstable when the
mode energy exceeds 10⁴ times its start (the preloaded contacts then open), grows 100-fold from
the first to the last third of the run, or the engine raises InstabilityError. dt is bisected
to {('0.2' if quick else '0.02')} %.

Analytic limits: undamped leapfrog ω·Δt < 2. The engine evaluates the dashpot with the overlap
rate extrapolated to the force time, ṡ ≈ 1.5 ṡ_(n−½) − 0.5 ṡ_(n−3/2); for x'' = −ω²x − 2ζωṡ
this gives the characteristic polynomial z³ + (a² + 3ζa − 2)z² + (1 − 4ζa)z + ζa = 0 (a = ωΔt),
whose largest root leaves the unit circle at a_crit(ζ) (a plain lagged dashpot would allow
a < 2(√(1+ζ²) − ζ), larger). Round-off always seeds the chain's normal mode, so a test of a
slower mode is limited by the normal one (twisting at r_k = 1); at r_k = 2 the twisting mode
is the fastest and shows its own limit. N_crit = π/(2ω₀Δt_crit) in the sense of Eq. 3.23.

| mode | η | rolling | r_k | ω/ω₀ | limiting mode | a_crit analytic | a_crit measured | Δ | N_crit analytic | N_crit measured |
|---|---|---|---|---|---|---|---|---|---|---|
{lim}

A free colliding pair (ζ = η, ω = ω₀) has N_crit = π/(2 a_crit(η)): {pr}. The thesis's
N > 4 is not enough for ε ≲ 0.1 with this dashpot (see hardcases for what happens there).

Energy of the undamped chain over {40 if quick else 200} periods (centred energy with
v_n = (v_(n−½) + v_(n+½))/2; the shadow energy ½m v_(n−½)·v_(n+½) + V is the leapfrog's exact
invariant):

| N | ω dt | max centred error | leapfrog bound | drift per period | shadow change |
|---|---|---|---|---|---|
{dr}

Restitution error against N (head-on, 8 phases): ε = 1 (η = 0, energy error of a collision)
and ε = 0.3:

| N | ε = 1 mean | ε = 1 worst phase | ε = 0.3 mean | ε = 0.3 worst phase |
|---|---|---|---|---|
{er}
"""
    return {"figures": figs, "markdown": md, "assertions": asserts,
            "plots": {"stability": lambda: _plot_stab(rows), "energy": lambda: _plot_drift(drift, eps_rows)}}


def _plot_stab(rows):
    fig = _fig()
    ax = fig.add_subplot(111)
    z = np.linspace(0.0, 3.0, 121)
    ax.plot(z, [ST.a_crit(x) for x in z], "k-", label="extrapolated dashpot (engine), analytic")
    ax.plot(z, [ST.a_crit(x, "lagged") for x in z], "b--", label="lagged dashpot, analytic")
    nr = [r for r in rows if r["mode"] == "normal"]
    ax.plot([r["zeta_mode"] for r in nr], [r["a_crit_measured"] for r in nr], "ro", label="measured, normal mode")
    other = [r for r in rows if r["mode"] != "normal"]
    ax.plot([0.0] * len(other), [r["omega_over_omega0"] * r["a_crit_measured"] / r["omega_over_omega0"]
                                 for r in other], "gs", mfc="none", label="measured, other modes")
    ax.set_xlabel("modal damping ratio ζ")
    ax.set_ylabel("ω·Δt at the stability limit")
    ax.set_title("Stability limit of the engine's integrator")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _plot_drift(drift, eps_rows):
    fig = _fig()
    ax = fig.add_subplot(111)
    N = [r["N"] for r in drift]
    ax.loglog(N, [r["max_rel_error_centred"] for r in drift], "o-", label="chain: max centred energy error")
    ax.loglog(N, [r["leapfrog_bound_centred"] for r in drift], "k:", label="leapfrog bound")
    ax.loglog(N, [max(r["max_rel_error_shadow"], 1e-16) for r in drift], "x-", label="chain: shadow energy change")
    for eps in (1.0, 0.3):
        rr = [r for r in eps_rows if r["eps_target"] == eps]
        ax.loglog([r["N"] for r in rr], [max(abs(r["rel_error_mean"]), 1e-16) for r in rr], "s--",
                  label=f"collision ε = {eps}: |ε error| (mean)")
    ax.set_xlabel("N (Eq. 3.23)")
    ax.set_ylabel("relative error")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title("Energy and restitution error against N")
    return fig


# ======================================================================================
# inertial (sweep)
# ======================================================================================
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
* *Cell update order*: with the cell sheared the difference appears from the first records even
  without rolling resistance ({d['shear, no rolling resistance']['diff_after_first_record']:.1e} after {spc // (30 if quick else 200)} steps), while the
  perturbed engine is still identical to itself: it is systematic, not chaos. It scales with the
  imposed strain (at γ₀ = 10⁻⁹ both engines respond alike to 0.3 % of the response). YADE
  updates the cell by forward Euler at the start of each step and moves the particles' affine
  part through their velocities (NewtonIntegrator homoDeform), engine_ext maps positions and cell
  together with the exact step map after the forces; the two schedules place the affine
  increment of a step differently, and the difference is then amplified by the packing (the run
  without rolling resistance is the least stable one). This part was measured, not derived to
  the last digit.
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
