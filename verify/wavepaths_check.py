"""The registered check of the wave-strain theory (verify/wavepaths.py): RSN(z/lambda), Love AR
and the equal-strain amplitudes, checked against their own limits and the thesis's table 4.2,
with its figures. The theory itself is in verify/wavepaths.py."""
from __future__ import annotations

import math

import numpy as np

from .registry import assertion, register
from .wavepaths import (COMPONENTS, LOVE_EXAMPLE, PATH_KEYS, alpha_over_beta_from_poisson, eqv_increment_closed_form,
                        love_ar, love_dispersion_residual, path_series, rayleigh_secular, rsn_general, rsn_thesis,
                        summary)


def _pct(x):
    return f"{100 * x:.3f} %"


@register("wavepaths", part="theory", description="RSN(z/λ), Love AR, equal-strain amplitudes")
def check_theory(quick=False):
    s = summary(quick)
    cR = s["rayleigh_incompressible"]
    love = s["love_example"]
    z_test = np.linspace(0.0, 1.0, 201)
    z_test = z_test[np.abs(z_test - cR["rsn_pole_z_over_lambda"]) > 1e-3]
    dev_rsn = float(np.max(np.abs(rsn_general(z_test) - rsn_thesis(z_test)) /
                           np.maximum(1.0, rsn_thesis(z_test))))
    res = love_dispersion_residual(love["c_m_per_s"], **LOVE_EXAMPLE)
    closed_dev = max(abs(s["increments_per_cycle"][k] / s["increments_closed_form"][k] - 1)
                     for k in PATH_KEYS)
    used_dev, phase_dev = studies_amplitudes_check()
    asserts = [
        assertion("Rayleigh secular equation residual (incompressible)",
                  rayleigh_secular(cR["c2_over_beta2"]), 1e-12),
        assertion("γ_α - γ_β - 0.704 (printed constant)",
                  cR["decay_gamma_alpha_minus_gamma_beta"] - 0.704, 1e-3),
        assertion("1 - c²/(2β²) - 0.544 (printed constant)",
                  cR["b_one_minus_c2_over_2beta2"] - 0.544, 1e-3),
        assertion("Eq. 4.17 vs potentials, incompressible (max rel., off the pole)", dev_rsn, 1e-10),
        assertion("Love dispersion residual at the root", res, 1e-9),
        assertion("equal ε*eqv increments across the nine paths (max rel. spread)",
                  s["max_rel_spread_of_increments"], 1e-4),
        assertion("numerical increment vs elliptic-integral closed form (max rel.)",
                  closed_dev, 1e-6 if quick else 1e-7),
        assertion("SH reference increment vs 4γ/√3 (rel.)",
                  s["sh_reference_increment_per_cycle"] / s["sh_reference_increment_exact"] - 1,
                  1e-12),
        assertion("campaign amplitudes (studies.physics.wavepaths): closed-form increment vs SH's 4γ/√3 (max rel.)",
                  used_dev, 1e-7),
        assertion("campaign phases (studies.physics.wavepaths) vs this path definition (max abs. strain diff.)",
                  phase_dev, 1e-15),
    ]
    amp_rows = []
    for r in s["comparison_with_printed"]:
        p, c = r["printed_percent"], r["computed_percent"]
        amp_rows.append(
            f"| {r['path']} | {c['eps']:.3f} / {p['eps']:.2f} | {c['gxy']:.3f} / {p['gxy']:.2f} | "
            f"{c['gyz']:.3f} / {p['gyz']:.2f} | {c['gzx']:.3f} / {p['gzx']:.2f} | "
            f"{r['printed_increment_over_SH']:.3f} | {'ok' if r['matches'] else '**' + r['finding'] + '**'} |")
    depths = s["rsn_depths_z_over_lambda"]
    dtxt = "; ".join(f"RSN = {k[3:]} at z/λ = " + ", ".join(f"{z:.4f}" for z in v)
                     for k, v in depths.items())
    ld = love["depth_m_for_AR"]
    ltxt = ", ".join(f"AR = {k[2:]} at z = {v:.2f} m" if v is not None else f"AR = {k[2:]}: not in layer"
                     for k, v in ld.items())
    md = f"""**What is checked.** Campaign 1 loads the specimen along strain paths that waves
impose on an element of ground: SH (one shear strain), Love (two shear strains a quarter
period apart, ratio AR = max γ_yz / max γ_xy) and Rayleigh (pure shear ε_z = −ε_x with a
shear γ_zx a quarter period apart, ratio RSN = max γ_zx / max ε_z). The theory part
derives those ratios from the elastic wave solutions and computes each path's amplitudes
from the equal-strain rule (Eq. 4.18), then compares them with the thesis's table 4.2.

*Rayleigh wave, homogeneous half-space.* The secular equation (2 − ξ)² = 4γ_αγ_β,
ξ = c²/β², solved numerically in the incompressible limit (α → ∞, γ_α = 1), gives
c/β = {cR['c_over_beta']:.6f}, γ_β = √(1 − ξ) = {cR['gamma_beta']:.6f}, so
γ_α − γ_β = **{cR['decay_gamma_alpha_minus_gamma_beta']:.6f}** (printed 0.704) and
1 − c²/(2β²) = **{cR['b_one_minus_c2_over_2beta2']:.6f}** (printed 0.544). The ratio of
|γ_zx| to the pure-shear amplitude from the potentials equals Eq. 4.17,
RSN = 2|(e^{{0.704kz}} − 1)/(1 − 0.544 e^{{0.704kz}})|, to round-off. RSN = 0 at the
surface, has a pole (ε_x = 0, pure γ_zx) at **z/λ = {cR['rsn_pole_z_over_lambda']:.5f}**,
and tends to **2γ_α/(1 − c²/2β²) = {cR['rsn_deep_limit']:.5f}** at depth. {dtxt}.
For ν = 0.3 (compressible): c/β = {s['rayleigh_nu0.3']['c_over_beta']:.4f}, pole
z/λ = {s['rayleigh_nu0.3']['rsn_pole_z_over_lambda']:.4f}, deep limit
{s['rayleigh_nu0.3']['rsn_deep_limit']:.4f}.

*Love wave, layer over half-space* (example: f = {LOVE_EXAMPLE['f_Hz']:g} Hz, H = {LOVE_EXAMPLE['H_m']:g} m,
β1 = {LOVE_EXAMPLE['beta1_m_per_s']:g} m/s, ρ1 = {LOVE_EXAMPLE['rho1_kg_per_m3']:g}, β2 =
{LOVE_EXAMPLE['beta2_m_per_s']:g} m/s, ρ2 = {LOVE_EXAMPLE['rho2_kg_per_m3']:g}; depth z from the free
surface). Fundamental mode c = {love['c_m_per_s']:.3f} m/s (λ = {love['wavelength_m']:.2f} m),
dispersion residual {res:.1e}. In the layer AR(z) = ν1|tan(kν1 z)| (0 at the surface,
{love['ar_at_interface_layer_side']:.3f} at the interface); in the half-space AR = ν2 =
{love['ar_halfspace']:.4f}. {ltxt}.

*Equal-strain amplitudes.* Each path's per-cycle ε*_eqv increment, integrated over one
steady cycle with {s['n_samples_per_cycle']} samples, is scaled to SH's at γ = 1 %
(4γ/√3 = {s['sh_reference_increment_exact']:.6f}); the numerical integral agrees with the
exact elliptic-integral perimeter to {closed_dev:.1e}. Computed / printed, in %:

| path | ε_x or ε_z | γ_xy | γ_yz | γ_zx | printed row's increment / SH's | finding |
|---|---|---|---|---|---|---|
{chr(10).join(amp_rows)}

Reading of the flagged rows: the printed Love AR = 0.25 and AR = 4 rows each obey the rule
but carry each other's labels under AR = max γ_yz / max γ_xy (the printed AR = 0.25 row has
γ_yz/γ_xy ≈ 4). The printed Rayleigh RSN = 4 row (ε 0.83 %, γ_zx 0.21 %) breaks the rule
(its increment is {s['comparison_with_printed'][8]['printed_increment_over_SH']:.2f}x SH's);
it is the correct RSN = 4 pair ({_pct(s['amplitudes']['Rayleigh_RSN4']['eps'])},
{_pct(s['amplitudes']['Rayleigh_RSN4']['gzx'])}) with the two columns exchanged, not the
RSN = 0.25 row (0.489 %, 0.122 %) inverted.
"""
    return {"figures": s, "markdown": md, "assertions": asserts,
            "plots": {"rsn": lambda: _plot_rsn(cR), "love_ar": lambda: _plot_love(love),
                      "paths": lambda: _plot_paths(s["amplitudes"])}}


def studies_amplitudes_check(gamma_sh=0.01, n_samples=400):
    """The amplitudes and phases campaign 1 runs on (studies.physics.wavepaths, the code under test),
    checked by this module's own derivation: (max relative deviation of their exact per-cycle
    increment (elliptic-integral closed form) from SH's 4γ/√3, max absolute difference between
    their one-cycle strain series and path_series of this module)."""
    from studies.physics import wavepaths as used

    ref = 4.0 * gamma_sh / math.sqrt(3.0)
    keys = PATH_KEYS + ("Love_AR2.5", "Rayleigh_RSN0.5")
    amps = used.equal_strain_amplitudes(gamma_sh, keys=keys)
    inc_dev = max(abs(eqv_increment_closed_form(a) / ref - 1.0) for a in amps.values())
    ser_dev = 0.0
    for a in amps.values():
        mine, theirs = path_series(a, n_samples), used.path_series(a, n_samples)
        ser_dev = max(ser_dev, max(float(np.max(np.abs(mine[c] - theirs[c]))) for c in COMPONENTS))
    return inc_dev, ser_dev


def _plot_rsn(cR):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.0))
    ax = fig.add_subplot(111)
    z = np.linspace(0.0, 0.8, 1601)
    ax.plot(z, rsn_thesis(z), "k-", label="Eq. 4.17 (computed constants)")
    ax.plot(z[::40], rsn_general(z[::40]), "ro", mfc="none", ms=4, label="from potentials, ν = 0.5")
    ax.plot(z, rsn_general(z, alpha_over_beta_from_poisson(0.3)), "b--", label="potentials, ν = 0.3")
    ax.axvline(cR["rsn_pole_z_over_lambda"], color="0.6", lw=0.8)
    ax.axhline(cR["rsn_deep_limit"], color="0.6", lw=0.8, ls=":")
    ax.set_ylim(0, 12)
    ax.set_xlabel("z/λ (depth / Rayleigh wavelength)")
    ax.set_ylabel("RSN = max γ_zx / max ε_z")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _plot_love(love):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.6, 4.6))
    ax = fig.add_subplot(111)
    H = LOVE_EXAMPLE["H_m"]
    z = np.linspace(0.0, 1.5 * H, 600)
    ar = [love_ar(x, **LOVE_EXAMPLE) for x in z]
    ax.semilogx(np.maximum(ar, 1e-3), z, "k-")
    ax.axhline(H, color="0.6", lw=0.8)
    ax.invert_yaxis()
    ax.set_xlabel("AR = max γ_yz / max γ_xy")
    ax.set_ylabel("depth z [m]")
    ax.set_title(f"Love fundamental mode, {LOVE_EXAMPLE['f_Hz']:g} Hz", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    return fig


def _plot_paths(amps):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 9.4), constrained_layout=True)
    for i, k in enumerate(PATH_KEYS):
        ax = fig.add_subplot(3, 3, i + 1)
        ser = path_series(amps[k], 400)
        if k.startswith("Rayleigh"):
            x, y, lx, ly = ser["ez"], ser["gzx"], "ε_z", "γ_zx"
        else:
            x, y, lx, ly = ser["gxy"], ser["gyz"], "γ_xy", "γ_yz"
        ax.plot(100 * x, 100 * y, "k-")
        ax.set_aspect("equal")
        ax.set_xlim(-1.1, 1.1)
        ax.set_ylim(-1.1, 1.1)
        ax.set_title(k, fontsize=9)
        ax.set_xlabel(lx + " [%]", fontsize=8)
        ax.set_ylabel(ly + " [%]", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle("Strain paths at equal ε*_eqv increment per cycle (SH γ = 1 %)")
    return fig
