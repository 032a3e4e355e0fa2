"""Cross-check: engine_ext against LAMMPS (GRANULAR, Debian's lmp), as crossengine does against YADE.

The deck comes from studies.peers.lammps (the bench's mapping). This check re-derives the
constants it must hold from the thesis's equations (k_n = E d / 2 for equal spheres,
Eq. 3.7-3.8; the dashpot rate eta_n0 = 2 eta sqrt(k_n / m*), Eq. 3.10-3.11, with eta from
Eq. 3.12 inverted by verify.restitution_theory) and compares the two engines' forces at rest:

- First step: the cached verify specimen at rest (velocities and spins zero, no history),
  forces and torques on every particle after one force evaluation of each engine
  (engine_ext's first step; LAMMPS's `run 0`, dumped at %.17g), and the stress tensor.
  `first_step_max_rel_force_diff` = max over particles of |F_ee - F_lmp| / max |F_lmp|.

Not compared: the stress path over a cycle. Under `fix deform remap x` LAMMPS moves the
positions affinely but its contact velocities hold only the peculiar part, so its tangential
springs do not see the imposed shear; engine_ext's do (the affine field enters the relative
velocity). The two paths then differ by the law, not by round-off (see LAW_DIFFERENCES).
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from . import engine_common as ec
from .registry import register
from .restitution_theory import eta_from_epsilon

MU, MU_R, RESTITUTION = 0.5, 0.3, 0.3
TOL_FORCE = 1e-9   # the data file and dump are exact (%.17g); LAMMPS forms ghost images as x + L


def expected_constants(d_m, young_Pa=ec.E_PA, rho=ec.RHO, restitution=RESTITUTION):
    """The mapping's constants from the thesis's equations, computed here independently."""
    kn = young_Pa * d_m / 2.0                                # two springs E d in series
    m = rho * math.pi * d_m ** 3 / 6.0
    eta = eta_from_epsilon(restitution)                      # Eq. 3.12, verify's own inversion
    return dict(kn=kn, eta_n0=2.0 * eta * math.sqrt(kn / (m / 2.0)))


def first_step(kind="quick"):
    from studies.peers import lammps
    base, info = ec.specimen(kind)
    x, r, H = np.asarray(base.positions_m), np.asarray(base.radii_m, float), np.asarray(base.cell_H_m)
    e = ec.ee()
    mat = dict(young_Pa=ec.E_PA, density_kg_m3=ec.RHO, mu=MU, mu_rolling=MU_R, restitution=RESTITUTION)
    sim = e.simulation(x, r, H, material=e.material(**mat), options=e.options(rolling=True))
    sim.step()
    f_ee, t_ee, s_ee = sim.forces_N, sim.torques_Nm, sim.stress_Pa()
    law = lammps.lammps_law(mat, 2.0 * r[0])
    want = expected_constants(2.0 * r[0])
    with tempfile.TemporaryDirectory(prefix="verify_lammps_") as tmp:
        lammps.write_data(Path(tmp) / "specimen.data", x, r, H, ec.RHO)
        deck = lammps.deck(law, "specimen.data", sim.dt_s, 0, forces_dump="forces.dump", thermo_every=1)
        res = lammps.run_deck(tmp, deck, name="in.first_step")
        dump = lammps.read_forces_dump(Path(tmp) / "forces.dump")
    row = res["thermo"][-1]
    s_lmp = np.array([[row[2], row[5], row[6]], [row[5], row[3], row[7]], [row[6], row[7], row[4]]])
    scale = np.abs(dump["forces_N"]).max()
    return dict(n_particles=len(r), specimen=info,
                kn_rel_diff=abs(law["kn_N_per_m"] / want["kn"] - 1.0),
                eta_n0_rel_diff=abs(law["eta_n0_per_s"] / want["eta_n0"] - 1.0),
                first_step_max_rel_force_diff=float(np.abs(f_ee - dump["forces_N"]).max() / scale),
                first_step_max_torque_Nm=float(max(np.abs(t_ee).max(), np.abs(dump["torques_Nm"]).max())),
                first_step_max_rel_stress_diff=float(np.abs(s_ee - s_lmp).max() / np.abs(s_lmp).max()),
                stress_kPa_engine=np.diag(s_ee / 1e3).tolist(), stress_kPa_lammps=np.diag(s_lmp / 1e3).tolist())


@register("crosslammps", description="engine_ext against LAMMPS (pair_style granular): the first step")
def crosslammps(quick):
    from studies.peers.lammps import LAW_DIFFERENCES, lammps_available
    if not lammps_available():
        raise RuntimeError("lmp not found (Debian package lammps; scripts/setup.sh installs it)")
    fs = first_step("quick" if quick else "full")
    asserts = [
        dict(name="k_n of the deck = E d / 2", value=fs["kn_rel_diff"], tolerance=1e-14, ok=fs["kn_rel_diff"] <= 1e-14),
        dict(name="dashpot rate of the deck = 2 eta sqrt(k_n/m*)", value=fs["eta_n0_rel_diff"], tolerance=1e-14,
             ok=fs["eta_n0_rel_diff"] <= 1e-14),
        dict(name="first-step forces, engine_ext against LAMMPS", value=fs["first_step_max_rel_force_diff"],
             tolerance=TOL_FORCE, ok=fs["first_step_max_rel_force_diff"] <= TOL_FORCE),
        dict(name="first-step stress, engine_ext against LAMMPS", value=fs["first_step_max_rel_stress_diff"],
             tolerance=TOL_FORCE, ok=fs["first_step_max_rel_stress_diff"] <= TOL_FORCE),
        dict(name="no torque at rest on either side", value=fs["first_step_max_torque_Nm"], tolerance=0.0,
             ok=fs["first_step_max_torque_Nm"] == 0.0),
    ]
    md = [f"First step, {fs['n_particles']} equal spheres at rest with no history: per-particle forces agree "
          f"with LAMMPS's to {fs['first_step_max_rel_force_diff']:.1e} of the largest force, the stress to "
          f"{fs['first_step_max_rel_stress_diff']:.1e} (sigma_zz {fs['stress_kPa_engine'][2]:.3f} kPa both); "
          "the deck's k_n and dashpot rate are those of Eq. 3.7-3.12 to round-off.", "",
          "Where LAMMPS's law differs from the thesis's (studies/peers/lammps.py):", "",
          "| term | thesis / engine_ext | LAMMPS |", "|---|---|---|"]
    md += [f"| {t} | {a} | {b} |" for t, a, b in LAW_DIFFERENCES]
    return dict(figures=fs, assertions=asserts, markdown="\n".join(md))
