"""LIGGGHTS (3.8, Debian) as a peer engine: the thesis law mapped onto `pair_style gran`
with `model hooke/stiffness tangential history rolling_friction epsd2`, for the bench.

    text = deck(law, data_file, dt_s, steps, ...)   # law: studies.interop.lammps.lammps_law
    result = lammps.run_deck(workdir, text, exe=LIGGGHTS)

The data file is LAMMPS's (studies.interop.lammps.write_data): atom_style granular reads the
same columns. LAW_DIFFERENCES records, term by term, where this law differs from the thesis's.
"""
from __future__ import annotations

import os
import shutil

LIGGGHTS = os.environ.get("LIGGGHTS_EXECUTABLE", "liggghts")

LAW_DIFFERENCES = [
    ("normal spring", "k_n = E d_i E d_j / (E d_i + E d_j) per pair (Eq. 3.7-3.8)",
     "hooke/stiffness k_n per type pair (the same for equal spheres)"),
    ("normal dashpot", "c_n = 2 eta sqrt(m* k_n) (Eq. 3.10), rate extrapolated to t_n",
     "gamma_n m* v_n (absolute_damping off) with gamma_n = c_n / m*; the lagged rate"),
    ("first dashpot impulse", "scaled to the time in the step at which the contact began", "full from the first step"),
    ("end of contact", "F_n = max(0, ...)", "limitForce on: the same clamp"),
    ("tangential spring", "incremental F_t rotated rigidly with the contact frame, then capped",
     "tangential history: the elongation, projected onto the tangent plane and rescaled"),
    ("affine shear", "the imposed velocity gradient enters the relative contact velocity",
     "fix deform remap x: the relative velocity holds only the peculiar part"),
    ("rolling stiffness", "k_r = R_r^2 k_t (Eq. 3.20), R_r from the lever arms",
     "epsd2: k_r = 2.25 k_n mu_r^2 R_eff^2 (0.2 of the thesis's at mu_r = 0.3), R_eff from the radii"),
    ("rolling limit", "one moment with its twisting part, capped at mu_r R_r F_n",
     "mu_r R_eff F_n on the rolling part; no twisting resistance"),
    ("integrator", "leapfrog with the fluctuating velocity", "velocity Verlet (fix nve/sphere)"),
    ("shear programme", "simple shear by the cell's tilt",
     "constant-volume pure shear of the same strain (LIGGGHTS 3.8 has no ghosts in a triclinic box)"),
]


def liggghts_available() -> bool:
    return shutil.which(LIGGGHTS) is not None


def deck(law: dict, data_file: str, dt_s: float, steps: int, warmup: int = 0, gamma_xy: float = 0.0,
         frequency_hz: float = 5.0, skin_fraction: float = 0.05, lx_m: float | None = None) -> str:
    """The LIGGGHTS input script for the same specimen and law constants as studies.interop.lammps.deck,
    in an orthogonal box (write_data(..., triclinic=False)); stress printed by thermo as the
    pressure tensor of the virial."""
    L = law
    skin = skin_fraction * L["diameter_m"]
    out = [
        "# engine_ext bench peer: the thesis law mapped onto LIGGGHTS pair_style gran (studies/interop/liggghts.py)",
        "units si", "atom_style granular", "atom_modify map array", "boundary p p p",
        "newton off", "communicate single vel yes",
        f"read_data {data_file}",
        f"neighbor {skin:.17g} bin", "neigh_modify delay 0",
        f"fix m1 all property/global kn peratomtypepair 1 {L['kn_N_per_m']:.17g}",
        f"fix m2 all property/global kt peratomtypepair 1 {L['kt_N_per_m']:.17g}",
        f"fix m3 all property/global gamman peratomtypepair 1 {L['eta_n0_per_s']:.17g}",
        "fix m4 all property/global gammat peratomtypepair 1 0.0",
        f"fix m5 all property/global coefficientFriction peratomtypepair 1 {L['mu']:.17g}",
        f"fix m6 all property/global coefficientRollingFriction peratomtypepair 1 {L['mu_rolling']:.17g}",
        "pair_style gran model hooke/stiffness tangential history rolling_friction epsd2 limitForce on",
        "pair_coeff * *",
        f"timestep {dt_s:.17g}",
        "fix integrate all nve/sphere",
        "compute stress all pressure thermo_temp virial",  # the virial part only: no kinetic term
        "thermo_style custom step time c_stress[1] c_stress[2] c_stress[3] c_stress[4] c_stress[5] c_stress[6]",
        f"thermo {max(1, steps)}",
    ]
    if gamma_xy:
        # LIGGGHTS 3.8 makes no ghost atoms in a triclinic box, so no tilt: the same shear strain
        # as constant-volume pure shear, eps_xx = gamma/2 and y taking the volume (z fixed).
        if lx_m is None:
            raise ValueError("lx_m: the cell width is needed for the shear amplitude")
        out.append(f"fix shear all deform 1 x wiggle {0.5 * gamma_xy * lx_m:.17g} {1.0 / frequency_hz:.17g} "
                   "y volume remap x")
    if warmup:
        out.append(f"run {warmup}")
    if steps:
        out.append(f"run {steps}")
    return "\n".join(out) + "\n"
