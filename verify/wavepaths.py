"""Wave-induced strain paths: Rayleigh RSN(z/λ), Love AR(z), equal-strain amplitudes.

Conventions
* Depth z >= 0 is measured from the free surface downward; waves travel along +x.
* Strains: ε_x = ∂u_x/∂x, ε_z = ∂u_z/∂z, and engineering shear strains
  γ_zx = ∂u_x/∂z + ∂u_z/∂x, γ_xy = ∂u_y/∂x, γ_yz = ∂u_y/∂z (u_y only depends on x and
  z, so these are the full engineering strains).  In the element test the same
  amplitudes are applied as displacement-gradient components (docs/CONVENTIONS.md).
* Amplitudes are fractions (0.01 = 1 %).

References: K. Aki & P. G. Richards, *Quantitative Seismology* (2nd ed., 2002), §5.3
(Love waves, Rayleigh waves, half-space); J. D. Achenbach, *Wave Propagation in Elastic
Solids* (1973), §5.11 (Rayleigh) and §8 (Love).  Derivations: docs/verify_theory.md.
"""
from __future__ import annotations

import math

import numpy as np

# ======================================================================================
# (a) Rayleigh wave on a homogeneous half-space
# ======================================================================================


def _q_from(alpha_over_beta):
    """q = β²/α²; α/β = inf (incompressible) gives q = 0."""
    ab = float(alpha_over_beta)
    if math.isinf(ab) and ab > 0:
        return 0.0
    # α/β = sqrt((2-2ν)/(1-2ν)) > 2/sqrt(3) for any Poisson ratio ν in (-1, 0.5).
    if not math.isfinite(ab) or ab <= 2.0 / math.sqrt(3.0):
        raise ValueError(f"alpha_over_beta must be > 2/sqrt(3) (Poisson ratio > -1) or inf, "
                         f"got {alpha_over_beta!r}")
    return 1.0 / (ab * ab)


def alpha_over_beta_from_poisson(nu):
    """α/β = sqrt((2 - 2ν)/(1 - 2ν)); ν -> 0.5 gives inf."""
    nu = float(nu)
    if not math.isfinite(nu) or not (-1.0 < nu <= 0.5):
        raise ValueError(f"nu (Poisson ratio) must be in (-1, 0.5], got {nu!r}")
    if nu == 0.5:
        return math.inf
    return math.sqrt((2.0 - 2.0 * nu) / (1.0 - 2.0 * nu))


def rayleigh_secular(xi, alpha_over_beta=math.inf):
    """R(ξ) = (2 - ξ)² - 4 sqrt(1 - ξ q) sqrt(1 - ξ), ξ = c²/β², q = β²/α²."""
    q = _q_from(alpha_over_beta)
    return (2.0 - xi) ** 2 - 4.0 * math.sqrt(1.0 - xi * q) * math.sqrt(1.0 - xi)


def rayleigh_xi(alpha_over_beta=math.inf):
    """Root ξ = c_R²/β² in (0, 1) of the Rayleigh equation.  ξ = 0 is a trivial root, so we
    solve R(ξ)/ξ, which is < 0 near 0 (R ≈ -2ξ(1-q)) and = 1 at ξ = 1."""
    from scipy.optimize import brentq

    _q_from(alpha_over_beta)  # validates
    g = lambda x: rayleigh_secular(x, alpha_over_beta) / x  # noqa: E731
    return brentq(g, 1e-6, 1.0, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)


def rayleigh_constants(alpha_over_beta=math.inf):
    """Constants of the Rayleigh wave.  In the incompressible limit (default):
    decay = γ_α - γ_β ('0.704') and b = 1 - c²/(2β²) ('0.544') of thesis Eq. 4.17."""
    q = _q_from(alpha_over_beta)
    xi = rayleigh_xi(alpha_over_beta)
    ga = math.sqrt(1.0 - xi * q)
    gb = math.sqrt(1.0 - xi)
    a_x = 1.0 - xi * q / 2.0   # = (1 + γ_α²)/2, weight of the P part in (ε_x-ε_z)/2
    b = 1.0 - xi / 2.0          # weight of the S part
    kz_pole = math.log(a_x / b) / (ga - gb)
    return {
        "alpha_over_beta": float(alpha_over_beta),
        "c_over_beta": math.sqrt(xi), "c2_over_beta2": xi,
        "gamma_alpha": ga, "gamma_beta": gb,
        "decay_gamma_alpha_minus_gamma_beta": ga - gb,
        "b_one_minus_c2_over_2beta2": b,
        "p_weight_one_minus_c2_over_2alpha2": a_x,
        "rsn_deep_limit": 2.0 * ga / b,
        "kz_pole": kz_pole,
        "rsn_pole_z_over_lambda": kz_pole / (2.0 * math.pi),
    }


def _z_over_lambda(z_over_lambda):
    z = np.asarray(z_over_lambda, dtype=float)
    if not np.all(np.isfinite(z)) or np.any(z < 0):
        raise ValueError("z_over_lambda (depth / wavelength) must be finite and >= 0")
    return z


def rsn_general(z_over_lambda, alpha_over_beta=math.inf):
    """RSN = max|γ_zx| / max|(ε_x - ε_z)/2| from the potentials (any Poisson ratio):

        ε_x = k²A[-e^{-kγ_α z} + b e^{-kγ_β z}],  ε_z = k²A[γ_α² e^{-kγ_α z} - b e^{-kγ_β z}]
        γ_zx = -2i γ_α k²A[e^{-kγ_α z} - e^{-kγ_β z}]

    In the incompressible limit ε_z = -ε_x exactly, so the denominator is the pure-shear
    amplitude |ε_x|; the factor -i puts γ_zx a quarter period from ε."""
    z = _z_over_lambda(z_over_lambda)
    c = rayleigh_constants(alpha_over_beta)
    kz = 2.0 * math.pi * z
    ea = np.exp(-c["gamma_alpha"] * kz)
    eb = np.exp(-c["gamma_beta"] * kz)
    num = 2.0 * c["gamma_alpha"] * np.abs(ea - eb)
    den = np.abs(c["p_weight_one_minus_c2_over_2alpha2"] * ea - c["b_one_minus_c2_over_2beta2"] * eb)
    with np.errstate(divide="ignore"):
        out = num / den
    return out if out.ndim else float(out)


def rsn_thesis(z_over_lambda, decay=None, b=None):
    """Thesis Eq. 4.17: RSN = 2|(e^{a kz} - 1)/(1 - b e^{a kz})| with a = γ_α - γ_β, b =
    1 - c²/(2β²), both computed for the incompressible half-space unless given."""
    z = _z_over_lambda(z_over_lambda)
    if decay is None or b is None:
        c = rayleigh_constants(math.inf)
        decay = c["decay_gamma_alpha_minus_gamma_beta"] if decay is None else decay
        b = c["b_one_minus_c2_over_2beta2"] if b is None else b
    X = np.exp(decay * 2.0 * math.pi * z)
    with np.errstate(divide="ignore"):
        out = 2.0 * np.abs((X - 1.0) / (1.0 - b * X))
    return out if out.ndim else float(out)


def rsn_depths_z_over_lambda(rsn):
    """Depths z/λ at which Eq. 4.17 gives the value rsn (incompressible half-space).

    With X = e^{a kz}: above the pole (X < 1/b) RSN = 2(X-1)/(1-bX) rises from 0 to inf,
    X = (R + 2)/(2 + R b); below it RSN = 2(X-1)/(bX-1) falls from inf to 2/b,
    X = (R - 2)/(R b - 2), which exists only for R > 2/b."""
    R = float(rsn)
    if not math.isfinite(R) or R < 0:
        raise ValueError(f"rsn must be finite and >= 0, got {rsn!r}")
    c = rayleigh_constants(math.inf)
    a, b = c["decay_gamma_alpha_minus_gamma_beta"], c["b_one_minus_c2_over_2beta2"]
    out = [math.log((R + 2.0) / (2.0 + R * b)) / a / (2.0 * math.pi)]
    if R * b > 2.0:
        out.append(math.log((R - 2.0) / (R * b - 2.0)) / a / (2.0 * math.pi))
    return out


# ======================================================================================
# (b) Love wave: layer (β1, ρ1, H) over a half-space (β2, ρ2)
# ======================================================================================


def _pos(name, v):
    x = float(v)
    if not math.isfinite(x) or x <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    return x


def _love_args(f_Hz, H_m, beta1_m_per_s, rho1_kg_per_m3, beta2_m_per_s, rho2_kg_per_m3):
    f = _pos("f_Hz", f_Hz)
    H = _pos("H_m", H_m)
    b1 = _pos("beta1_m_per_s", beta1_m_per_s)
    r1 = _pos("rho1_kg_per_m3", rho1_kg_per_m3)
    b2 = _pos("beta2_m_per_s", beta2_m_per_s)
    r2 = _pos("rho2_kg_per_m3", rho2_kg_per_m3)
    if b2 <= b1:
        raise ValueError(f"beta2_m_per_s must exceed beta1_m_per_s ({b1}) for Love waves "
                         f"to exist, got {beta2_m_per_s!r}")
    return f, H, b1, r1, b2, r2


def love_dispersion_residual(c_m_per_s, f_Hz, H_m, beta1_m_per_s, rho1_kg_per_m3,
                             beta2_m_per_s, rho2_kg_per_m3):
    """tan(k H ν1) - μ2 ν2/(μ1 ν1), ν1 = sqrt(c²/β1² - 1), ν2 = sqrt(1 - c²/β2²)."""
    f, H, b1, r1, b2, r2 = _love_args(f_Hz, H_m, beta1_m_per_s, rho1_kg_per_m3,
                                      beta2_m_per_s, rho2_kg_per_m3)
    c = float(c_m_per_s)
    k = 2 * math.pi * f / c
    n1 = math.sqrt(c * c / (b1 * b1) - 1.0)
    n2 = math.sqrt(1.0 - c * c / (b2 * b2))
    mu1, mu2 = r1 * b1 * b1, r2 * b2 * b2
    return math.tan(k * H * n1) - mu2 * n2 / (mu1 * n1)


def love_fundamental(f_Hz, H_m, beta1_m_per_s, rho1_kg_per_m3, beta2_m_per_s, rho2_kg_per_m3):
    """Fundamental Love mode at frequency f.  Solve G(c) = k H ν1 - atan(μ2ν2/(μ1ν1)) = 0
    (the n = 0 branch of the tan equation).  G rises monotonically on (β1, β2): k H ν1 =
    ωH sqrt(1/β1² - 1/c²) grows with c and the atan term falls, with G(β1+) = -π/2 and
    G(β2-) = ωH sqrt(1/β1² - 1/β2²) > 0, so there is exactly one root -- bracketed."""
    from scipy.optimize import brentq

    f, H, b1, r1, b2, r2 = _love_args(f_Hz, H_m, beta1_m_per_s, rho1_kg_per_m3,
                                      beta2_m_per_s, rho2_kg_per_m3)
    w = 2 * math.pi * f
    mu1, mu2 = r1 * b1 * b1, r2 * b2 * b2

    def G(c):
        n1 = math.sqrt(max(c * c / (b1 * b1) - 1.0, 0.0))
        n2 = math.sqrt(max(1.0 - c * c / (b2 * b2), 0.0))
        return w / c * H * n1 - math.atan2(mu2 * n2, mu1 * n1)

    span = b2 - b1
    c = brentq(G, b1 + 1e-13 * span, b2 - 1e-13 * span, xtol=1e-13 * b2,
               rtol=4 * np.finfo(float).eps, maxiter=200)
    k = w / c
    n1 = math.sqrt(c * c / (b1 * b1) - 1.0)
    n2 = math.sqrt(1.0 - c * c / (b2 * b2))
    return {"c_m_per_s": c, "k_per_m": k, "wavelength_m": 2 * math.pi / k, "nu1": n1,
            "nu2": n2, "mu1_Pa": mu1, "mu2_Pa": mu2, "kHnu1": k * H * n1,
            "ar_at_interface_layer_side": n1 * math.tan(k * n1 * H),
            "ar_halfspace": n2}


def love_ar(z0_m, f_Hz, H_m, beta1_m_per_s, rho1_kg_per_m3, beta2_m_per_s, rho2_kg_per_m3):
    """AR = max|γ_yz| / max|γ_xy| at depth z0 (from the free surface).

    Layer (0 <= z <= H): u_y = A cos(k ν1 z) e^{i(kx-ωt)}  (stress-free surface: ∂u_y/∂z = 0
    at z = 0; with z' = H - z the height above the interface this is the brief's
    cos(ν1 k (H - z'))).  γ_xy = i k u_y, γ_yz = -k ν1 A sin(k ν1 z) e^{...}:
        AR(z) = ν1 |tan(k ν1 z)|, a quarter period apart (factor i).
    Half-space (z > H): u_y = C e^{-k ν2 (z - H)}, AR = ν2 (constant).
    AR jumps at z = H by μ2/μ1 (traction, not strain, is continuous)."""
    z = float(z0_m)
    if not math.isfinite(z) or z < 0:
        raise ValueError(f"z0_m (depth below the free surface) must be >= 0, got {z0_m!r}")
    m = love_fundamental(f_Hz, H_m, beta1_m_per_s, rho1_kg_per_m3, beta2_m_per_s,
                         rho2_kg_per_m3)
    if z <= float(H_m):
        return m["nu1"] * abs(math.tan(m["k_per_m"] * m["nu1"] * z))
    return m["nu2"]


def love_depth_for_ar(ar, f_Hz, H_m, beta1_m_per_s, rho1_kg_per_m3, beta2_m_per_s,
                      rho2_kg_per_m3):
    """Depth z in the layer where AR(z) = ar: z = atan(ar/ν1)/(k ν1); None if the layer
    does not reach that AR (ar > AR at the interface)."""
    ar = float(ar)
    if not math.isfinite(ar) or ar < 0:
        raise ValueError(f"ar must be finite and >= 0, got {ar!r}")
    m = love_fundamental(f_Hz, H_m, beta1_m_per_s, rho1_kg_per_m3, beta2_m_per_s,
                         rho2_kg_per_m3)
    z = math.atan(ar / m["nu1"]) / (m["k_per_m"] * m["nu1"])
    return z if z <= float(H_m) else None


# Worked example (documented choice, not from the thesis): a soft 10 m layer over stiffer
# ground, at the thesis's loading frequency 5 Hz; AR = 0.25, 1 and 4 all occur in the layer.
LOVE_EXAMPLE = dict(f_Hz=5.0, H_m=10.0, beta1_m_per_s=150.0, rho1_kg_per_m3=1800.0,
                    beta2_m_per_s=400.0, rho2_kg_per_m3=2000.0)

# ======================================================================================
# (c) Equal-strain rule (thesis Eq. 4.18)
# ======================================================================================

COMPONENTS = ("ex", "ey", "ez", "gxy", "gyz", "gzx")


def eqv_increment(series):
    """Σ sqrt((2/9)[(Δεx-Δεy)² + (Δεy-Δεz)² + (Δεz-Δεx)²] + (1/3)(Δγxy²+Δγyz²+Δγzx²))
    over consecutive samples.  series: dict of 1-D arrays keyed by COMPONENTS (missing
    ones are zero)."""
    n = None
    for v in series.values():
        n = len(v)
        break
    d = {c: np.diff(np.asarray(series.get(c, np.zeros(n)), dtype=float)) for c in COMPONENTS}
    q = (2.0 / 9.0) * ((d["ex"] - d["ey"]) ** 2 + (d["ey"] - d["ez"]) ** 2
                       + (d["ez"] - d["ex"]) ** 2) \
        + (1.0 / 3.0) * (d["gxy"] ** 2 + d["gyz"] ** 2 + d["gzx"] ** 2)
    return float(np.sum(np.sqrt(q)))


def path_series(amp, n_samples=20000):
    """One steady cycle (ωt from 0 to 2π, n_samples intervals) for amplitudes
    amp = {eps, gxy, gyz, gzx}:
    * ε_z = eps sin ωt, ε_x = -eps sin ωt (pure shear; ε_y = 0), γ_zx = gzx cos ωt
      (Rayleigh: quarter period after ε);
    * Love: the larger of gxy, gyz takes sin ωt and the smaller cos ωt; at equality
      γ_yz takes the cosine (spec/model.md §5).  A single nonzero one takes sin (SH)."""
    n = int(n_samples)
    if n < 8:
        raise ValueError(f"n_samples must be >= 8, got {n_samples!r}")
    th = np.linspace(0.0, 2.0 * math.pi, n + 1)
    s, c = np.sin(th), np.cos(th)
    e = float(amp.get("eps", 0.0))
    gxy, gyz, gzx = (float(amp.get(k, 0.0)) for k in ("gxy", "gyz", "gzx"))
    out = {"ex": -e * s, "ey": np.zeros_like(th), "ez": e * s}
    out["gzx"] = gzx * (c if e != 0.0 else s)
    if gxy != 0.0 and gyz != 0.0:
        if gyz <= gxy:
            out["gxy"], out["gyz"] = gxy * s, gyz * c
        else:
            out["gxy"], out["gyz"] = gxy * c, gyz * s
    else:
        out["gxy"], out["gyz"] = gxy * s, gyz * s
    return out


def eqv_increment_per_cycle(amp, n_samples=20000):
    return eqv_increment(path_series(amp, n_samples))


def eqv_increment_closed_form(amp):
    """Exact per-cycle increment: the strain point runs around an ellipse in the metric of
    Eq. 4.18, so the increment is (1/√3) x the perimeter of an ellipse with semi-axes
    (gxy, gyz) for Love, and (2 eps, gzx) for Rayleigh (pure shear counts as 2·eps because
    (2/9)·6·eps² = (1/3)(2 eps)²).  Perimeter 4 a E(1 - b²/a²), a >= b, E = complete
    elliptic integral of the second kind (scipy.special.ellipe, parameter m)."""
    from scipy.special import ellipe

    e = abs(float(amp.get("eps", 0.0)))
    gxy, gyz, gzx = (abs(float(amp.get(k, 0.0))) for k in ("gxy", "gyz", "gzx"))
    if e != 0.0 or gzx != 0.0:
        if gxy or gyz:
            raise ValueError("closed form covers Love (gxy, gyz) or Rayleigh (eps, gzx) paths")
        a, b = 2.0 * e, gzx
    else:
        a, b = gxy, gyz
    a, b = max(a, b), min(a, b)
    if a == 0.0:
        return 0.0
    return 4.0 * a * ellipe(1.0 - (b / a) ** 2) / math.sqrt(3.0)


PATH_KEYS = ("SHH", "SHV", "Love_AR0.25", "Love_AR1", "Love_AR4", "Rayleigh_RSN0",
             "Rayleigh_RSN0.25", "Rayleigh_RSN1", "Rayleigh_RSN4")


def path_shape(key):
    """Unit shape of a path (to be scaled): Love AR = max γ_yz / max γ_xy; Rayleigh RSN =
    max γ_zx / max ε_z."""
    z = {"eps": 0.0, "gxy": 0.0, "gyz": 0.0, "gzx": 0.0}
    if key == "SHH":
        z["gxy"] = 1.0
    elif key == "SHV":
        z["gyz"] = 1.0
    elif key.startswith("Love_AR"):
        ar = float(key[len("Love_AR"):])
        z["gxy"], z["gyz"] = 1.0, ar
    elif key.startswith("Rayleigh_RSN"):
        rsn = float(key[len("Rayleigh_RSN"):])
        z["eps"], z["gzx"] = 1.0, rsn
    else:
        raise ValueError(f"key must be one of {PATH_KEYS} (or Love_AR<x>, Rayleigh_RSN<x>), "
                         f"got {key!r}")
    return z


def sh_reference_increment(gamma_sh=0.01, n_samples=20000):
    """Per-cycle ε*_eqv increment of SH at amplitude gamma_sh (exact value 4γ/√3)."""
    g = _pos("gamma_sh", gamma_sh)
    return eqv_increment_per_cycle({"gxy": g}, n_samples)


def equal_strain_amplitudes(gamma_sh=0.01, n_samples=20000, keys=PATH_KEYS):
    """Amplitudes (fractions) of each path, scaled so that its per-cycle ε*_eqv increment
    equals that of SH at gamma_sh.  The increment is homogeneous of degree 1 in the
    amplitudes, so one numerical integration per shape gives the exact scale factor."""
    ref = sh_reference_increment(gamma_sh, n_samples)
    out = {}
    for k in keys:
        shape = path_shape(k)
        s = ref / eqv_increment_per_cycle(shape, n_samples)
        out[k] = {c: s * v for c, v in shape.items()}
    return out


# Table 4.2 as printed (reference/thesis_tables.md), in %, for comparison only.
PRINTED_TABLE_4_2_PERCENT = {
    "SHH": {"eps": 0.00, "gxy": 1.00, "gyz": 0.00, "gzx": 0.00},
    "SHV": {"eps": 0.00, "gxy": 0.00, "gyz": 1.00, "gzx": 0.00},
    "Love_AR0.25": {"eps": 0.00, "gxy": 0.23, "gyz": 0.93, "gzx": 0.00},
    "Love_AR1": {"eps": 0.00, "gxy": 0.64, "gyz": 0.64, "gzx": 0.00},
    "Love_AR4": {"eps": 0.00, "gxy": 0.93, "gyz": 0.23, "gzx": 0.00},
    "Rayleigh_RSN0": {"eps": 0.50, "gxy": 0.00, "gyz": 0.00, "gzx": 0.00},
    "Rayleigh_RSN0.25": {"eps": 0.49, "gxy": 0.00, "gyz": 0.00, "gzx": 0.12},
    "Rayleigh_RSN1": {"eps": 0.41, "gxy": 0.00, "gyz": 0.00, "gzx": 0.41},
    "Rayleigh_RSN4": {"eps": 0.83, "gxy": 0.00, "gyz": 0.00, "gzx": 0.21},
}
_ROW_NAMES = {"SHH": "SHH", "SHV": "SHV", "Love AR=0.25": "Love_AR0.25",
              "Love AR=1": "Love_AR1", "Love AR=4": "Love_AR4",
              "Rayleigh RSN=0": "Rayleigh_RSN0", "Rayleigh RSN=0.25": "Rayleigh_RSN0.25",
              "Rayleigh RSN=1": "Rayleigh_RSN1", "Rayleigh RSN=4": "Rayleigh_RSN4"}


def read_printed_table(path):
    """Parse table 4.2 from reference/thesis_tables.md into {key: {eps, gxy, gyz, gzx}} in %."""
    out = {}
    in_table = False
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("## "):
                in_table = "Table 4.2" in line
                continue
            if not in_table or not line.startswith("|"):
                continue
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if cells[0] in _ROW_NAMES:
                v = [float(c.rstrip("%")) for c in cells[1:5]]
                out[_ROW_NAMES[cells[0]]] = dict(zip(("eps", "gxy", "gyz", "gzx"), v))
    return out


def _swap(key, row):
    r = dict(row)
    if key.startswith("Love"):
        r["gxy"], r["gyz"] = row["gyz"], row["gxy"]
    elif key.startswith("Rayleigh"):
        r["eps"], r["gzx"] = row["gzx"], row["eps"]
    return r


def compare_with_printed(computed=None, printed_percent=None, rounding_percent=0.0051):
    """Row-by-row comparison.  For each printed row: the ratio of its per-cycle increment
    to SH's (1 means the row obeys the rule, within rounding), whether it matches the
    computed amplitudes within the 2-decimal rounding, and if not, which reading of it
    does (its columns swapped, or another row's computed values)."""
    computed = computed or equal_strain_amplitudes()
    printed_percent = printed_percent or PRINTED_TABLE_4_2_PERCENT
    ref = eqv_increment_closed_form({"gxy": 0.01})
    rows = []

    def close(p, c):
        return all(abs(p[k] - 100.0 * c[k]) <= rounding_percent for k in ("eps", "gxy", "gyz",
                                                                         "gzx"))

    for key in PATH_KEYS:
        p = printed_percent[key]
        c = computed[key]
        pf = {k: v / 100.0 for k, v in p.items()}
        try:
            ratio = eqv_increment_closed_form(pf) / ref
        except ValueError:
            ratio = eqv_increment_per_cycle(pf) / sh_reference_increment()
        ok = close(p, c)
        finding = "matches the rule (within 2-decimal rounding)" if ok else ""
        if not ok:
            if close(_swap(key, p), c):
                finding = ("columns swapped: the printed numbers are this path's correct "
                           "amplitudes with " + ("γ_xy and γ_yz" if key.startswith("Love")
                                                 else "ε and γ_zx") + " exchanged")
            for other in PATH_KEYS:
                if other != key and close(p, computed[other]):
                    finding = (f"label swapped: the printed row equals the computed "
                               f"{other} amplitudes")
                    if key.startswith("Love"):
                        ar_p = p["gyz"] / p["gxy"] if p["gxy"] else math.inf
                        finding += (f" (printed γ_yz/γ_xy = {ar_p:.2f}, while AR = "
                                    f"max γ_yz / max γ_xy = {key.split('AR')[1]})")
            if not finding:
                finding = "does not follow the rule"
        if abs(ratio - 1.0) > 0.02:
            finding += f"; its increment is {ratio:.3f} x SH's (violates Eq. 4.18 rule)"
        rows.append({"path": key, "printed_percent": p,
                     "computed_percent": {k: 100.0 * v for k, v in c.items()},
                     "printed_increment_over_SH": ratio, "matches": ok, "finding": finding})
    return rows


def summary(quick=False):
    n = 4000 if quick else 20000
    amps = equal_strain_amplitudes(0.01, n)
    cR = rayleigh_constants(math.inf)
    cR_nu03 = rayleigh_constants(alpha_over_beta_from_poisson(0.3))
    ref_num = sh_reference_increment(0.01, n)
    incs = {k: eqv_increment_per_cycle(v, n) for k, v in amps.items()}
    closed = {k: eqv_increment_closed_form(v) for k, v in amps.items()}
    love = love_fundamental(**LOVE_EXAMPLE)
    love_depths = {f"AR{a:g}": love_depth_for_ar(a, **LOVE_EXAMPLE) for a in (0.25, 1.0, 4.0)}
    return {
        "n_samples_per_cycle": n,
        "amplitudes": amps,
        "sh_reference_increment_per_cycle": ref_num,
        "sh_reference_increment_exact": 4 * 0.01 / math.sqrt(3),
        "increments_per_cycle": incs,
        "increments_closed_form": closed,
        "max_rel_spread_of_increments": max(abs(v / ref_num - 1) for v in incs.values()),
        "comparison_with_printed": compare_with_printed(amps),
        "rayleigh_incompressible": cR,
        "rayleigh_nu0.3": cR_nu03,
        "rsn_decay_constant": cR["decay_gamma_alpha_minus_gamma_beta"],
        "rsn_b_constant": cR["b_one_minus_c2_over_2beta2"],
        "rsn_deep_limit": cR["rsn_deep_limit"],
        "rsn_pole_z_over_lambda": cR["rsn_pole_z_over_lambda"],
        "rsn_depths_z_over_lambda": {f"RSN{r:g}": rsn_depths_z_over_lambda(r)
                                     for r in (0.25, 1.0, 4.0)},
        "love_example": {"params": LOVE_EXAMPLE, **love, "depth_m_for_AR": love_depths},
    }
