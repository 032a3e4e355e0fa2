"""Small helpers shared by the engine checks (verify/checks_*.py): number formatting, a
matplotlib figure, YADE's rows of the restitution table."""
from __future__ import annotations

import math

from . import collisions as C
from . import crossengine as X


def _fmt(x, spec=".4g"):
    if x is None:
        return "—"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return format(x, spec)


def _fig():
    from matplotlib.figure import Figure
    return Figure(figsize=(6.4, 4.2))


def _yade_rows(quick):
    """YADE's rows of the simulated-restitution table (verify.yade_collisions), or ([], why)."""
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
