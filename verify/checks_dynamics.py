"""Engine checks, dynamics: simulated restitution (with YADE's) and the empirical stability limits of the timestep."""
from __future__ import annotations

import time

import numpy as np

from . import engine_common as ec
from .registry import assertion, register
from . import collisions as C
from . import stability as ST
from .check_helpers import _fig, _fmt, _yade_rows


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
