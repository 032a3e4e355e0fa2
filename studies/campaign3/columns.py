"""The columns of a reconsolidation branch's time series (unit and meaning of each), shared by
the branch (studies.campaign3.reconsolidation) and its outputs (studies.campaign3.outputs)."""
from studies.core.runner import Column, column_index

COLUMNS = [Column(*c) for c in (
    ("t_s", "s", "time since the start of reconsolidation"),
    ("step", "-", "engine steps since the start of reconsolidation"),
    ("eps_v", "-", "vertical strain (H_start - H) / H_start, compression > 0"),
    ("e", "-", "void ratio between the walls"),
    ("sv_kPa", "kPa", "sigma'_v = sigma_zz of the measurement region (Love-Weber)"),
    ("sh_kPa", "kPa", "sigma'_h = (sigma_xx + sigma_yy) / 2 of the region"),
    ("p_kPa", "kPa", "p' of the region"),
    ("K0", "-", "sigma'_h / sigma'_v of the region"),
    ("sv_top_wall_kPa", "kPa", "top wall's normal force / area"),
    ("sv_bottom_wall_kPa", "kPa", "bottom wall's normal force / area"),
    ("Z", "-", "coordination number 2 Nc / Np, whole specimen"),
    ("Zm", "-", "mechanical coordination number (particles with >= 2 contacts), whole specimen"),
    ("unstable_frac", "-", "(N0 + N1) / N: share of particles with fewer than 2 contacts"),
    ("I", "-", "inertial number rate d50 sqrt(rho / sigma'_v)"),
    ("kinetic_J", "J", "kinetic energy"),
    ("mean_overlap", "-", "mean s_n / d of the pair contacts"),
)]
COL = column_index(COLUMNS)
