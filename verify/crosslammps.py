"""Cross-check: engine_ext against LAMMPS (GRANULAR, Debian's lmp), as crossengine does against YADE.

The deck comes from studies.interop.lammps (the bench's mapping). This check re-derives the
constants it must hold from the thesis's equations (k_n = E d / 2 for equal spheres,
Eq. 3.7-3.8; the dashpot rate eta_n0 = 2 eta sqrt(k_n / m*), Eq. 3.10-3.11, with eta from
Eq. 3.12 inverted by verify.restitution_theory) and compares the two engines:

- First step: the cached verify specimen at rest (velocities and spins zero, no history),
  forces and torques on every particle after one force evaluation of each engine
  (engine_ext's first step; LAMMPS's `run 0`, dumped at %.17g), and the stress tensor.
  `first_step_max_rel_force_diff` = max over particles of |F_ee - F_lmp| / max |F_lmp|.

- One cycle (part "cycle"): constant-volume simple shear x += gamma0 sin(2 pi f t) z from the
  same specimen at rest, no dashpot (restitution 1), on engine_ext (StrainPath gzx) and on
  LAMMPS with the imposed field in the contact velocities (studies.interop.lammps.cycle_deck:
  `remap v`, the streaming profile and its d/dt as a force). Under the bench's `remap x` the
  contact velocities would hold only the peculiar part, so LAMMPS's tangential springs would not
  see the shear at all. `cycle_max_rel_deviatoric_stress_diff` = max_t |s_ee - s_lmp|_F /
  max_t |s_lmp|_F, beside the engine against itself from positions perturbed by 1e-12, over the
  cycle and over its first 2 %, with rolling resistance on and off in both.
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
    from studies.interop import lammps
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
    s_lmp = lammps.stress_tensor_Pa(res["thermo"][-1])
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
    from studies.interop.lammps import LAW_DIFFERENCES, lammps_available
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
          "Where LAMMPS's law differs from the thesis's (studies/interop/lammps.py):", "",
          "| term | thesis / engine_ext | LAMMPS |", "|---|---|---|"]
    md += [f"| {t} | {a} | {b} |" for t, a, b in LAW_DIFFERENCES]
    return dict(figures=fs, assertions=asserts, markdown="\n".join(md))


def _deviator(S):
    return S - np.trace(S, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)


def _frob(A):
    return np.sqrt((A ** 2).sum(axis=(1, 2)))


def shear_cycle(rolling=True, gamma0=0.005, frequency_hz=50.0, samples=100, kind="quick"):
    """Stress paths (compression-positive, Pa) of engine_ext, engine_ext from perturbed positions,
    and LAMMPS over one cycle; the relative deviatoric differences over the cycle and its first 2 %."""
    from studies.interop import lammps
    base, _ = ec.specimen(kind)
    x, r, H = np.asarray(base.positions_m), np.asarray(base.radii_m, float), np.asarray(base.cell_H_m)
    e = ec.ee()
    mat = dict(young_Pa=ec.E_PA, density_kg_m3=ec.RHO, mu=MU, mu_rolling=MU_R, restitution=1.0)

    def engine(perturb):
        xx = x * (1.0 + perturb * np.random.default_rng(11).uniform(-1, 1, x.shape)) if perturb else x
        sim = e.simulation(xx, r, H, material=e.material(**mat), options=e.options(rolling=rolling))
        sim.set_strain_path(e.strain_path(frequency_hz=frequency_hz, ramp_cycles=0.0, gzx=gamma0))
        every = int(round(1.0 / (frequency_hz * sim.dt_s))) // samples
        out = []
        for _ in range(samples):
            sim.run(every)
            out.append(sim.stress_Pa().copy())
        return sim.dt_s, every, np.array(out)
    dt, every, s_ee = engine(0.0)
    s_pert = engine(1e-12)[2]
    with tempfile.TemporaryDirectory(prefix="verify_lammps_") as tmp:
        lammps.write_data(Path(tmp) / "specimen.data", x, r, H, ec.RHO)
        deck = lammps.cycle_deck(lammps.lammps_law(mat, 2.0 * r[0]), "specimen.data", dt, every * samples, gamma0,
                                 frequency_hz, float(H[2, 2]), every, rolling=rolling)
        rows = np.array(lammps.run_deck(tmp, deck, name="in.cycle")["thermo"])[1:]
    s_lmp = np.array([lammps.stress_tensor_Pa(q) for q in rows])
    out = dict(rolling=rolling, gamma0=gamma0, frequency_hz=frequency_hz, steps=every * samples, dt_s=dt,
               n_particles=len(r), sigma_xz_kPa_engine=(s_ee[:, 0, 2] / 1e3).tolist(),
               sigma_xz_kPa_lammps=(s_lmp[:, 0, 2] / 1e3).tolist())
    for tag, m in (("cycle", samples), ("first2pct", max(1, samples // 50))):
        scale = _frob(_deviator(s_lmp[:m])).max()
        out[f"{tag}_max_rel_deviatoric_stress_diff"] = float(_frob(_deviator(s_ee[:m]) - _deviator(s_lmp[:m])).max() / scale)
        out[f"{tag}_perturbed_floor"] = float(_frob(_deviator(s_ee[:m]) - _deviator(s_pert[:m])).max() / scale)
    return out


@register("crosslammps", part="cycle", description="engine_ext against LAMMPS: one constant-volume shear cycle")
def crosslammps_cycle(quick):
    from studies.interop.lammps import lammps_available
    if not lammps_available():
        raise RuntimeError("lmp not found (Debian package lammps; scripts/setup.sh installs it)")
    on, off = shear_cycle(rolling=True), shear_cycle(rolling=False)
    d = on["cycle_max_rel_deviatoric_stress_diff"]
    figs = {f"rolling_{k}": v for k, v in on.items() if not isinstance(v, list)}
    figs.update({f"no_rolling_{k}": v for k, v in off.items() if not isinstance(v, list)})
    asserts = [dict(name="one-cycle deviatoric stress path, engine_ext against LAMMPS (rolling on)", value=d,
                    tolerance=0.3, ok=d <= 0.3)]
    md = [f"One cycle of gamma = {on['gamma0']*100:.1f} % at {on['frequency_hz']:.0f} Hz ({on['steps']} steps, "
          f"{on['n_particles']} spheres, no dashpot), LAMMPS with the streaming profile:", "",
          "| | over the cycle | over its first 2 % |", "|---|---|---|"]
    for label, src in (("rolling on", on), ("rolling off", off)):
        for what, key in (("engine_ext - LAMMPS", "max_rel_deviatoric_stress_diff"),
                          ("engine_ext - itself from 1e-12", "perturbed_floor")):
            md.append(f"| {label}: {what} | {src['cycle_' + key]:.2e} | {src['first2pct_' + key]:.2e} |")
    md += ["", "Over the first 2 % the difference is orders of magnitude above the engine's own divergence "
           "from 1e-12: it is systematic, a difference of law (LAW_DIFFERENCES), not of round-off. Switching "
           "the rolling and twisting springs off in both removes part of it; the rest lies in what LAMMPS cannot "
           "switch off: the tangential spring's projection and rescaling against the rigid rotation, and the "
           "integrator (velocity Verlet with the streaming force against the leapfrog with exact step maps)."]
    return dict(figures=figs, assertions=asserts, markdown="\n".join(md))
