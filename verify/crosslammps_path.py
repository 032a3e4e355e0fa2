"""Cross-check: a campaign-1 path on engine_ext against the same path exported to LAMMPS
(studies.interop.lammps_path), one cycle at full amplitude on the quick specimen, with the law's
differing terms switched off in both engines one after another.

Both start from the deck's own specimen (read back from its data file) with every spring at
zero, since a LAMMPS data file holds no contact history. Rayleigh RSN = 1 (the pure shear
a = eps_z = -eps_x and gamma_zx, so lengths and a tilt of the LAMMPS box) with no ramp, at the
quick frequency. Measured per variant: max over the outputs (t > 0) of |s_ee - s_lmp|_F /
p'0 for the deviatoric stress, with s_lmp the virial stress mapped back to engine axes, over
the first 10 % of the cycle and over the cycle; and the same for engine_ext against itself
from positions perturbed by 1e-12 (the chaotic floor).

Variants: the full law; twisting off in both (LAMMPS caps rolling and twisting apart, the thesis
one moment, Eq. 3.21); rolling and twisting off (its rolling radius is R_eff, the thesis's the
lever arms); and then also mu = 1e3 in both (no Coulomb sliding: LAMMPS projects and rescales
the tangential spring, engine_ext rotates it rigidly and caps it). Without a ramp the engine's
cell is F(t) F(0)^-1 H0 (it moves by step maps), and the deck follows it.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from .registry import register

VARIANTS = (("full law", dict()), ("twisting off", dict(twisting=False)),
            ("rolling and twisting off", dict(rolling=False)),
            ("rolling, twisting and sliding off (mu = 1e3)", dict(rolling=False, mu=1e3)))
EARLY = 0.1            # the first tenth of the cycle


def _dev(S):
    return S - np.trace(S, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)


def _stress(series):
    c = series
    S = np.zeros((len(c["t_s"]), 3, 3))
    for (i, j), k in (((0, 0), "sxx_kPa"), ((1, 1), "syy_kPa"), ((2, 2), "szz_kPa"), ((0, 1), "sxy_kPa"),
                      ((1, 2), "syz_kPa"), ((2, 0), "szx_kPa")):
        S[:, i, j] = S[:, j, i] = c[k]
    return S


def _engine_stress(deck, steps, perturb=0.0):
    from studies.interop.lammps_path import engine_simulation
    sim = engine_simulation(deck, 1, perturb)
    out = []
    for st in steps:
        sim.run(int(st) - int(sim.step_count))
        s = np.asarray(sim.stress_Pa())
        out.append(0.5 * (s + s.T) / 1e3)
    return np.array(out)


def path_variant(cfg, tmp, rolling=True, twisting=True, mu=None):
    from studies.interop import lammps_path
    from studies.campaign1.report import _read_series
    deck = Path(tmp) / f"deck_{int(rolling)}{int(twisting)}_{mu}"
    lammps_path.export(cfg, deck, cycles=1.0, rolling=rolling, twisting=twisting, mu=mu)
    s = lammps_path.run(deck, figures=False)
    lmp = _read_series(deck / cfg["label"])
    keep = lmp["t_s"] > 0
    steps, cyc = lmp["step"][keep], lmp["cycle"][keep]
    S_l = _stress(lmp)[keep]
    S_e = _engine_stress(deck, steps)
    S_p = _engine_stress(deck, steps, 1e-12)
    p0 = lmp["p_kPa"][0]
    out = dict(p0_kPa=p0, lammps_pps=s["lammps"]["particle_steps_per_s"], n_outputs=int(keep.sum()))
    for tag, m in (("early", cyc <= EARLY), ("cycle", cyc <= 1.0 + 1e-9)):
        d = np.sqrt((((_dev(S_e) - _dev(S_l))[m]) ** 2).sum(axis=(1, 2)))
        f = np.sqrt((((_dev(S_e) - _dev(S_p))[m]) ** 2).sum(axis=(1, 2)))
        out[f"{tag}_max_dev_diff_over_p0"] = float(d.max() / p0)
        out[f"{tag}_floor_over_p0"] = float(f.max() / p0)
    return out


@register("crosslammps", part="path", description="a campaign-1 path on engine_ext against its exported LAMMPS deck")
def crosslammps_path(quick):
    from studies.campaign1.config import run_config
    from studies.interop.lammps import lammps_available
    if not lammps_available():
        raise RuntimeError("lmp not found (Debian package lammps; scripts/setup.sh installs it)")
    n = 400 if quick else 2000
    with tempfile.TemporaryDirectory(prefix="verify_lammps_path_") as tmp:
        cfg = run_config("Rayleigh_RSN1", 0.79, n=n, cycles=1.0, ramp_cycles=0.0,
                         cache_dir=str(Path(tmp) / "specimens") if quick else None)
        res = {name: path_variant(cfg, tmp, **kw) for name, kw in VARIANTS}
    full = res["full law"]
    figs = {f"{name} | {k}": v for name, r in res.items() for k, v in r.items()}
    off = res["twisting off"]
    asserts = [
        dict(name="twisting off in both, one cycle: deviatoric stress, engine_ext against LAMMPS, / p'0",
             value=off["cycle_max_dev_diff_over_p0"], tolerance=0.02, ok=off["cycle_max_dev_diff_over_p0"] <= 0.02),
        dict(name="full law, one cycle: deviatoric stress, engine_ext against LAMMPS, / p'0",
             value=full["cycle_max_dev_diff_over_p0"], tolerance=0.1, ok=full["cycle_max_dev_diff_over_p0"] <= 0.1),
    ]
    md = [f"Rayleigh RSN = 1 at {cfg['frequency_hz']:g} Hz, full amplitude from t = 0 (no ramp), one cycle, {n} "
          "spheres, both engines from the deck's specimen with every spring at zero. Deviatoric stress, max over the "
          "outputs of |s_ee - s_lmp|_F / p'0, beside engine_ext against itself from 1e-12:", "",
          "| variant | first 10 %: vs LAMMPS | first 10 %: floor | cycle: vs LAMMPS | cycle: floor |",
          "|---|---|---|---|---|"]
    md += [f"| {name} | {r['early_max_dev_diff_over_p0']:.2e} | {r['early_floor_over_p0']:.2e} | "
           f"{r['cycle_max_dev_diff_over_p0']:.2e} | {r['cycle_floor_over_p0']:.2e} |" for name, r in res.items()]
    md += ["", "Over the first tenth the full law's difference is far above the floor: systematic, a difference of "
           "law. It lies mostly in the twisting term: with the twisting springs off in both it falls to about twice "
           "the floor over the cycle. The thesis caps one moment, bending and twisting together, at mu_r R_r F_n "
           "(Eq. 3.21); LAMMPS caps rolling at mu_r R_eff F_n and twisting at mu_tw F_n apart, so it lets a contact "
           "carry more moment. Rolling off as well changes little more. Without Coulomb sliding (mu = 1e3) the "
           "difference grows: the uncapped tangential springs grow large, and the engines carry them differently "
           "through the rearrangement (LAMMPS projects and rescales, engine_ext rotates rigidly; "
           "studies.interop.lammps.LAW_DIFFERENCES)."]
    return dict(figures=figs, assertions=asserts, markdown="\n".join(md))
