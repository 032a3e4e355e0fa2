"""LAMMPS (GRANULAR package) as a peer engine: one mapping of the thesis law onto
`pair_style granular`, used by the bench (throughput) and by the cross-check (verify).

    law = lammps_law(material_dict, diameter_m)          # constants, term by term
    write_data(path, positions_m, radii_m, cell_H_m, density_kg_m3)
    text = deck(law, data_file, dt_s, steps, ...)        # an input script
    result = run_deck(workdir, text, ranks=1)            # lmp (under mpirun for ranks > 1)

The law is the closest LAMMPS has (Debian's lammps 20220106):
`hooke` with `damping mass_velocity` (coefficient from Eq. 3.10), `limit_damping`,
`tangential linear_history`, `rolling sds` and `twisting sds`. Where it differs from the
thesis's law, LAW_DIFFERENCES says how, term by term; every run records it.
Units: SI (`units si`); stresses compression-positive (LAMMPS's pressure tensor of the
virial alone is the Love-Weber stress with that sign).
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

LMP = os.environ.get("LAMMPS_EXECUTABLE", "lmp")
MPIRUN = os.environ.get("MPIRUN_EXECUTABLE", "mpirun")

# Term by term: (term, the thesis / engine_ext, LAMMPS as mapped here).
LAW_DIFFERENCES = [
    ("normal spring", "k_n = E d_i E d_j / (E d_i + E d_j) per pair (Eq. 3.7-3.8)",
     "hooke k_n: one value per type pair; the same for equal spheres"),
    ("normal dashpot", "c_n = 2 eta sqrt(m* k_n) (Eq. 3.10); rate extrapolated to t_n (second order)",
     "damping mass_velocity: eta_n0 m* v_n with eta_n0 = c_n / m*; the lagged rate of the velocities"),
    ("first dashpot impulse", "scaled to the time in the step at which the contact began",
     "full c_n v_n from the first step"),
    ("end of contact", "F_n = max(0, k_n s + c_n ds/dt): the force ends before the overlap",
     "limit_damping: the same clamp of the total normal force at zero"),
    ("tangential spring", "incremental F_t, rotated rigidly with the contact frame (and twist), then capped",
     "linear_history: the spring's elongation, projected on the new tangent plane and rescaled"),
    ("Coulomb limit", "|F_t| <= mu F_n, the total normal force", "mu times the total normal force (the same)"),
    ("affine shear", "the imposed velocity gradient enters the relative contact velocity",
     "bench (deck): fix deform remap x moves positions affinely, the relative velocity holds only the "
     "peculiar part; cross-check (cycle_deck): remap v with the streaming profile, as the thesis"),
    ("shear programme (bench)", "gxy: y += gamma x (the cell's x vector tilts towards y)",
     "xy tilt: x += gamma y, the same simple shear with x and y exchanged (LAMMPS tilts only a lower "
     "cell vector along an upper axis)"),
    ("rolling radius", "R_r from the lever arms r - s/2 (Eq. 3.18)", "R_eff = R_i R_j / (R_i + R_j) from the radii"),
    ("rolling stiffness", "k_r = R_r^2 k_t (Eq. 3.20)", "rolling sds k_roll = k_t: M = R_eff^2 k_t theta"),
    ("rolling and twisting limits", "one moment (bending and twisting) capped at mu_r R_r F_n (Eq. 3.21)",
     "rolling capped at mu_r R_eff F_n and twisting capped at mu_tw F_n separately (mu_tw = mu_r R_eff)"),
    ("twisting stiffness", "the twisting part of omega_rel in the same spring k_r",
     "twisting sds k_twist = R_eff^2 k_t (the same for equal spheres)"),
    ("integrator", "leapfrog with the fluctuating velocity, Eq. 3.23 dt", "velocity Verlet (fix nve/sphere), same dt"),
    ("pair evaluation", "each pair once (half list), forces gathered per particle in a fixed order",
     "newton on: each pair once, forces added to both atoms (ghosts reverse-communicated)"),
]


class LammpsRunError(RuntimeError):
    """lmp failed, timed out, or wrote no timing line."""


def lammps_available() -> bool:
    return shutil.which(LMP) is not None


def lammps_law(material: dict, diameter_m: float) -> dict:
    """pair_coeff constants for equal spheres of diameter_m from the thesis's mixing.

    material: young_Pa, density_kg_m3, mu, mu_rolling, restitution (and optional
    stiffness_ratio)."""
    import engine_ext as ee
    E, rho, d = float(material["young_Pa"]), float(material["density_kg_m3"]), float(diameter_m)
    r = 0.5 * d
    m = rho * 4.0 / 3.0 * math.pi * r ** 3
    mat = ee.material(young_Pa=E, density_kg_m3=rho, restitution=float(material["restitution"]),
                      stiffness_ratio=float(material.get("stiffness_ratio", 1.0)), mu=float(material["mu"]),
                      mu_rolling=float(material["mu_rolling"]))
    c = ee._core.mix_pair(mat, r, m, r, m)                 # the engine's own mixing (Eq. 3.7-3.11)
    kn, kt, cn = c["kn_N_per_m"], c["kt_N_per_m"], c["cn_N_s_per_m"]
    m_eff = m * m / (m + m)                                 # Eq. 3.11 (LAMMPS's eta_n0 = c_n / m*)
    eta = mat.damping_ratio()
    r_eff = r * r / (r + r)
    return dict(kn_N_per_m=kn, kt_N_per_m=kt, damping_eta=eta, cn_N_s_per_m=cn,
                eta_n0_per_s=cn / m_eff, mu=float(material["mu"]), mu_rolling=float(material["mu_rolling"]),
                k_roll_N_per_m=kt, k_twist_Nm_per_rad=r_eff ** 2 * kt, mu_twist_m=float(material["mu_rolling"]) * r_eff,
                r_eff_m=r_eff, density_kg_m3=rho, diameter_m=d)


def _lammps_cell(cell_H_m):
    """LAMMPS's triclinic box (a along x, b in the xy plane) from the cell matrix (columns are
    the cell vectors); refuses a cell that is not in that form."""
    H = np.asarray(cell_H_m, float)
    if abs(H[1, 0]) > 1e-12 * H[0, 0] or abs(H[2, 0]) > 1e-12 * H[0, 0] or abs(H[2, 1]) > 1e-12 * H[1, 1]:
        raise ValueError("cell_H_m: LAMMPS needs an upper-triangular cell (a along x, b in the xy plane); "
                         "rotate the specimen first")
    return dict(lx=H[0, 0], ly=H[1, 1], lz=H[2, 2], xy=H[0, 1], xz=H[0, 2], yz=H[1, 2])


def write_data(path, positions_m, radii_m, cell_H_m, density_kg_m3, triclinic: bool = True,
               velocities_m_per_s=None, spins_rad_per_s=None) -> Path:
    """A LAMMPS data file (atom_style sphere, triclinic periodic cell), atoms wrapped into it.
    triclinic=False writes an orthogonal box (LIGGGHTS 3.8 makes no ghost atoms in a triclinic
    one), refused for a tilted cell. velocities_m_per_s and spins_rad_per_s, if given, go to a
    Velocities section (atom ids are the rows + 1)."""
    x = np.asarray(positions_m, float)
    r = np.asarray(radii_m, float)
    if np.ptp(r) > 1e-12 * r.max():
        raise ValueError("radii_m: the LAMMPS mapping takes equal spheres only (hooke has one k_n per type pair, "
                         "while the thesis mixes k_n per pair from the two diameters)")
    H = np.asarray(cell_H_m, float)
    b = _lammps_cell(H)
    if not triclinic and max(abs(b["xy"]), abs(b["xz"]), abs(b["yz"])) > 0.0:
        raise ValueError("cell_H_m: an orthogonal box was asked for, but the cell is tilted")
    s = np.linalg.solve(H, x.T).T
    s -= np.floor(s)
    xw = s @ H.T
    lines = ["LAMMPS data file from studies.interop.lammps (SI units)", "",
             f"{len(r)} atoms", "1 atom types", "",
             f"0.0 {b['lx']:.17g} xlo xhi", f"0.0 {b['ly']:.17g} ylo yhi", f"0.0 {b['lz']:.17g} zlo zhi",
             ] + ([f"{b['xy']:.17g} {b['xz']:.17g} {b['yz']:.17g} xy xz yz"] if triclinic else []) + [
             "", "Atoms # sphere", ""]
    lines += [f"{k + 1} 1 {2 * r[k]:.17g} {density_kg_m3:.17g} {xw[k, 0]:.17g} {xw[k, 1]:.17g} {xw[k, 2]:.17g}"
              for k in range(len(r))]
    if velocities_m_per_s is not None or spins_rad_per_s is not None:
        v = np.zeros_like(x) if velocities_m_per_s is None else np.asarray(velocities_m_per_s, float)
        w = np.zeros_like(x) if spins_rad_per_s is None else np.asarray(spins_rad_per_s, float)
        lines += ["", "Velocities", ""]
        lines += [f"{k + 1} " + " ".join(f"{c:.17g}" for c in (*v[k], *w[k])) for k in range(len(r))]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n")
    return path


def _setup(law: dict, data_file: str, dt_s: float, skin_fraction: float = 0.05, rolling: bool = True,
           twisting: bool = True) -> list:
    """The lines every deck starts with: SI units, the periodic specimen, the neighbour list with
    engine_ext's skin (skin_fraction of the diameter), the mapped law and the timestep.
    rolling=False drops the rolling and twisting springs (the engine's rolling slot off);
    twisting=False drops the twisting spring only."""
    L = law
    rolling_part = (f"rolling sds {L['k_roll_N_per_m']:.17g} 0.0 {L['mu_rolling']:.17g} " +
                    (f"twisting sds {L['k_twist_Nm_per_rad']:.17g} 0.0 {L['mu_twist_m']:.17g} " if twisting else "")
                    ) if rolling else ""
    return [
        "units si", "atom_style sphere", "atom_modify map array", "boundary p p p",
        "newton on", "comm_modify vel yes",
        f"read_data {data_file}",
        f"neighbor {skin_fraction * L['diameter_m']:.17g} bin", "neigh_modify delay 0 every 1 check yes",
        "pair_style granular",
        (f"pair_coeff * * hooke {L['kn_N_per_m']:.17g} {L['eta_n0_per_s']:.17g} damping mass_velocity "
         f"tangential linear_history {L['kt_N_per_m']:.17g} 0.0 {L['mu']:.17g} {rolling_part}limit_damping"),
        f"timestep {dt_s:.17g}",
    ]


_STRESS = ["compute stress all pressure NULL virial",
           "thermo_style custom step time c_stress[1] c_stress[2] c_stress[3] c_stress[4] c_stress[5] c_stress[6]",
           "thermo_modify format float %.10e"]


def deck(law: dict, data_file: str, dt_s: float, steps: int, warmup: int = 0, gamma_xy: float = 0.0,
         frequency_hz: float = 5.0, skin_fraction: float = 0.05, thermo_every: int = 0,
         forces_dump: str | None = None, ly_m: float | None = None) -> str:
    """The input script: the specimen, the mapped law, `fix nve/sphere`, and a constant-volume
    simple shear xy = gamma_xy ly sin(2 pi f t) (`fix deform wiggle`, remap x) from t = 0.

    forces_dump: write per-atom forces and torques at the initial positions (`run 0`) there.
    thermo_every > 0: the stress tensor (compression-positive, Pa) every so many steps."""
    out = ["# engine_ext bench peer: the thesis law mapped onto pair_style granular (studies/interop/lammps.py)"]
    out += _setup(law, data_file, dt_s, skin_fraction)
    out += ["fix integrate all nve/sphere"] + _STRESS + [f"thermo {thermo_every if thermo_every > 0 else max(1, steps)}"]
    if forces_dump:
        out += [f"dump forces all custom 1 {forces_dump} id fx fy fz tqx tqy tqz",
                "dump_modify forces sort id format float %.17g", "run 0", "undump forces"]
    if gamma_xy:
        if ly_m is None:
            raise ValueError("ly_m: the cell height is needed for the shear amplitude")
        out.append(f"fix shear all deform 1 xy wiggle {gamma_xy * ly_m:.17g} {1.0 / frequency_hz:.17g} remap x")
    if warmup:
        out.append(f"run {warmup}")
    if steps:
        out.append(f"run {steps}")
    return "\n".join(out) + "\n"


def cycle_deck(law: dict, data_file: str, dt_s: float, steps: int, gamma_zx: float, frequency_hz: float,
               lz_m: float, thermo_every: int, rolling: bool = True) -> str:
    """A constant-volume simple shear x += gamma_zx sin(2 pi f t) z (engine_ext's StrainPath gzx)
    in which the imposed field enters the contact velocities, as it does in engine_ext: `fix
    deform xz wiggle ... remap v`, velocities started on the streaming profile v_x = gamma_dot z
    and kept on it by the force m (gamma_ddot z + gamma_dot v_z) on x (d/dt of gamma_dot z), so
    that the peculiar velocity obeys m dv'/dt = F. rolling=False drops the rolling and twisting
    springs (the engine's rolling slot off)."""
    w = 2.0 * math.pi * frequency_hz
    out = ["# one cycle of constant-volume simple shear with the streaming profile (studies/interop/lammps.py)"]
    out += _setup(law, data_file, dt_s, rolling=rolling)
    out += [
        f"velocity all ramp vx 0.0 {gamma_zx * w * lz_m:.17g} z 0.0 {lz_m:.17g} sum yes units box",
        f"variable gd equal {gamma_zx * w:.17g}*cos({w:.17g}*time)",
        f"variable gdd equal {-gamma_zx * w * w:.17g}*sin({w:.17g}*time)",
        "variable fx atom mass*(v_gdd*z+v_gd*vz)",
        "fix integrate all nve/sphere",
        "fix stream all addforce v_fx 0.0 0.0",
        f"fix shear all deform 1 xz wiggle {gamma_zx * lz_m:.17g} {1.0 / frequency_hz:.17g} remap v",
    ] + _STRESS + [
        f"thermo {thermo_every}",
        f"run {steps}",
    ]
    return "\n".join(out) + "\n"


_LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def run_deck(workdir, text: str, ranks: int = 1, timeout_s: float = 1800, name: str = "in.bench",
             exe: str | None = None) -> dict:
    """Runs a deck in workdir with lmp (or exe: liggghts takes the same command line); returns the
    last timed loop (wall_s, steps, atoms, pps), the thermo rows of the last run, and the log
    path; `loops` lists every timed loop. Raises LammpsRunError with the log's tail."""
    exe = exe or LMP
    if shutil.which(exe) is None:
        raise LammpsRunError(f"executable {exe!r} not found (Debian packages lammps, liggghts)")
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / name).write_text(text)
    cmd = [exe, "-in", name, "-log", "log.lammps", "-screen", "none"]
    if ranks > 1:
        cmd = [MPIRUN, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks), "--bind-to", "core"] + cmd
    env = dict(os.environ, OMP_NUM_THREADS="1")
    t0 = time.perf_counter()
    try:
        cp = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=timeout_s, env=env)
    except subprocess.TimeoutExpired:
        raise LammpsRunError(f"{exe} timed out after {timeout_s} s in {workdir}")
    log = (workdir / "log.lammps").read_text() if (workdir / "log.lammps").exists() else ""
    if cp.returncode != 0 or not _LOOP.findall(log):
        raise LammpsRunError(f"{exe} exited with {cp.returncode} in {workdir}: {(log or cp.stderr)[-1500:]}")
    return dict(log_result(workdir / "log.lammps"), process_wall_s=time.perf_counter() - t0)


def log_result(log_path) -> dict:
    """From a LAMMPS log (run here, or by srun/mpirun elsewhere): the last timed loop (wall_s,
    ranks, steps, atoms, pps), every loop, the thermo rows of the last run, the log path."""
    log = Path(log_path).read_text()
    loops = _LOOP.findall(log)
    if not loops:
        raise LammpsRunError(f"{log_path}: no timed loop (the run did not finish)")
    wall, procs, steps, atoms = loops[-1]
    wall, steps, atoms = float(wall), int(steps), int(atoms)
    return dict(wall_s=wall, ranks=int(procs), steps=steps, atoms=atoms,
                loops=[dict(wall_s=float(a), steps=int(c), atoms=int(d)) for a, _, c, d in loops],
                pps=atoms * steps / wall if wall > 0 else float("nan"), process_wall_s=float("nan"),
                thermo=_last_thermo(log), log=str(log_path))


def thermo_blocks(log: str, header: str) -> list:
    """The thermo blocks of a log whose header line matches the regular expression `header`:
    for each, its rows of numbers (up to the first line that is not one of the header's width)."""
    out = []
    for m in re.finditer(r"^\s*(" + header + r")\s*$", log, re.M):
        width = len(m.group(1).split())
        rows = []
        for line in log[m.end():].lstrip("\n").splitlines():
            parts = line.split()
            if len(parts) != width:
                break
            try:
                rows.append([float(p) for p in parts])
            except ValueError:
                break
        out.append(rows)
    return out


def _last_thermo(log: str):
    """Rows (step, time_s, pxx, pyy, pzz, pxy, pxz, pyz) of the last thermo block of the decks here."""
    blocks = thermo_blocks(log, r"Step\s+Time(?:\s+(?:c_)?stress\[[1-6]\]?){6}")   # LIGGGHTS cuts "]"
    return blocks[-1] if blocks else []


def stress_tensor_Pa(row) -> np.ndarray:
    """The stress tensor (Pa, compression-positive) of a thermo row (step, time, pxx, pyy, pzz,
    pxy, pxz, pyz) of the decks here."""
    _, _, xx, yy, zz, xy, xz, yz = row
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def read_forces_dump(path) -> dict:
    """Per-atom forces (N) and torques (N m) of a `forces_dump`, in atom-id order."""
    lines = Path(path).read_text().splitlines()
    k = next(i for i, s in enumerate(lines) if s.startswith("ITEM: ATOMS"))
    a = np.array([[float(v) for v in s.split()] for s in lines[k + 1:] if s.strip()])
    a = a[np.argsort(a[:, 0])]
    return dict(id=a[:, 0].astype(int), forces_N=a[:, 1:4], torques_Nm=a[:, 4:7])
