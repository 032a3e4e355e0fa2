"""What a reconsolidation branch's compression curve says (pure functions of the time series):
the recompression index, the split of Delta e into a liquefied and a solidified part, and the
compression modulus E_s = d sigma'_v / d eps_v with its power-law fit E_s ~ sigma'_v^m.

The curve is read through its monotone envelope, sigma_env(i) = min over j >= i of sigma'_v(j):
the stress the specimen holds from output i on (a granular gas's collision spikes, which it does
not hold, drop out). Stresses in kPa, compression-positive; strain eps_v > 0 in compression.

Split rule (stated, not tuned): E_s is measured in bins of log10 sigma'_v a tenth of a decade
wide. A reference power law is fitted on the top decade below sigma'_v0 (where every branch ends
as a solid), and followed down one bin at a time while each bin's E_s stays within a factor of
FIT_FACTOR of it; two bins in a row outside end it (one noisy bin does not). The lowest stress so
reached is where the solidified part begins (solidified_entry_kPa); below it, e fell while the
stress the specimen held did not follow the solid's law: the liquefied part. m is the fit over
every bin reached, where they span a decade at least. A branch whose whole range follows the law has no liquefied part."""
from __future__ import annotations

import math

import numpy as np

BIN_DECADES = 0.1
FIT_FACTOR = 2.0
MIN_BINS = 5                      # half a decade of stress, at least, for a fit
TOP_DECADES = 1.0                 # the reference law's range: the top decade below sigma'_v0
M_MIN_DECADES = 1.0               # m is reported where the law was followed over a decade at least


def envelope(sigma):
    s = np.asarray(sigma, dtype=float)
    return np.minimum.accumulate(s[::-1])[::-1]


def recompression_index(e0, e, sigma_v0, sigma_start):
    """C_r = (e0 - e) / log10(sigma'_v0 / sigma'_v,start); None where the log is not > 0."""
    if not (sigma_start > 0 and sigma_v0 > sigma_start):
        return None
    return float((e0 - e) / math.log10(sigma_v0 / sigma_start))


def modulus_bins(eps, sigma):
    """[(sigma_mid, E_s)] (kPa, kPa) of the envelope, in log bins: E_s = d sigma / d eps between
    the strains at which the envelope first reaches each bin edge (bins it jumps across skipped)."""
    env = envelope(sigma)
    eps = np.asarray(eps, dtype=float)
    pos = env[env > 0]
    if len(pos) < 2:
        return []
    lo = math.floor(math.log10(pos.min()) / BIN_DECADES) * BIN_DECADES
    hi = math.log10(env.max())
    out = []
    edges = 10 ** np.arange(lo, hi + 1e-12, BIN_DECADES)
    first = [int(np.argmax(env >= s)) if (env >= s).any() else None for s in edges]
    for a in range(len(edges) - 1):
        ia, ib = first[a], first[a + 1]
        if ia is None or ib is None or eps[ib] <= eps[ia]:
            continue
        out.append((float(math.sqrt(edges[a] * edges[a + 1])), float((edges[a + 1] - edges[a]) / (eps[ib] - eps[ia]))))
    return out


def _fit(b):
    x, y = np.log10([v[0] for v in b]), np.log10([v[1] for v in b])
    m, c = np.polyfit(x, y, 1)
    return float(m), float(c)


def split(eps, e, sigma, sigma_start):
    """The split of the branch's Delta e (see the module's text): a dict with delta_e_liquefied,
    delta_e_solidified, solidified_entry_kPa, m_exponent (None with too few bins), the fitted
    bins and the E_s bins."""
    e = np.asarray(e, dtype=float)
    env = envelope(sigma)
    bins = modulus_bins(eps, sigma)
    total = float(e[0] - e[-1])
    res = dict(delta_e_total=total, delta_e_liquefied=0.0, delta_e_solidified=total, solidified_entry_kPa=None,
               m_exponent=None, fit_log10_A=None, bins=bins, fitted_bins=0, rule=__doc__.split("Split rule")[1].strip())
    if len(bins) < MIN_BINS:
        res["solidified_entry_kPa"] = float(max(env[0], 1e-12))
        return res
    top = bins[-1][0] * 10 ** (0.5 * BIN_DECADES)       # the upper edge of the top bin
    use = [b for b in bins if b[0] >= top / 10 ** TOP_DECADES]
    if len(use) < MIN_BINS:
        res["solidified_entry_kPa"] = float(max(env[0], 1e-12))
        return res
    m0, c0 = _fit(use)
    misses = 0
    for b in [b for b in bins if b[0] < use[0][0]][::-1]:
        pred = 10 ** (c0 + m0 * math.log10(b[0]))
        if pred / FIT_FACTOR <= b[1] <= pred * FIT_FACTOR:
            use, misses = [b] + [u for u in use if u[0] > b[0]], 0
        else:
            misses += 1
            if misses == 2:
                break
    m, c = _fit(use)
    if math.log10(use[-1][0] / use[0][0]) < M_MIN_DECADES - 1e-9:   # too short a range for an exponent
        m = None
    entry = use[0][0] / 10 ** (0.5 * BIN_DECADES)       # the lower edge of the lowest fitted bin
    if entry <= max(env[0], float(sigma_start)) * 10 ** BIN_DECADES:
        entry_i = 0                                   # the law holds from the start: no liquefied part
    else:
        entry_i = int(np.argmax(env >= entry))
    res.update(delta_e_liquefied=float(e[0] - e[entry_i]), delta_e_solidified=float(e[entry_i] - e[-1]),
               solidified_entry_kPa=float(env[entry_i]) if entry_i else float(max(env[0], 1e-12)),
               solidified_entry_index=entry_i, m_exponent=m, fit_log10_A=c, fitted_bins=len(use))
    return res
