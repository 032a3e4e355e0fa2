"""Campaign 1 (thesis ch. 4): liquefaction of a K0-consolidated periodic specimen under the
SH-, Love- and Rayleigh-wave strain paths, at constant volume (undrained, CV method).

Entry scripts: studies/sh.py, studies/love.py, studies/rayleigh.py (`run_script`); they run
under plain /usr/bin/python3 and inside YADE (`yade -n -x`, yade-batch). docs/campaign1.md
describes a run; docs/study_layer.md how this package sits on the shared runner.

What one path run does (quick mode is the default, `--reference` uses the thesis's rates):
1. The specimen (specimens.py): campaign-1 particles (studies.core.parameters.campaign(1)) in a
   periodic cell, K0-consolidated to p' = 100 kPa at the requested void ratio e (within
   0.005), made by studies.specimen on first use and kept in a SpecimenCache
   (results/specimens/quick/c1_e<e>_n<N>_s<seed>.npz; reference mode results/specimens/
   thesis/) with the engine's exact state (sidecar); --specimen FILE runs any dem-specimen
   file instead, e then being only a label.
2. The path (paths.py): amplitudes from the equal-eps*_eqv rule (studies.physics.wavepaths, SH at
   gamma = 1 %), ramped over 10 cycles; the engine's controller (ee.strain_path) makes the cell
   follow F(t) = [[exp(a),0,g_zx],[g_xy,1,g_yz],[0,0,exp(-a)]] relative to the consolidated cell.
3. The run (run.py on studies/core/runner.py): outputs every interval, stop at initial liquefaction
   (p' < 1e-3 kPa), at a maximum number of cycles, a maximum simulated time or a wall-clock
   limit (the last two resume); atomic checkpoints, a killed run resumes bit for bit.
4. The outputs (measures.py, outputs.py, figures.py): time series, summary.json, rose data,
   figures and a README in --out/<path_label>/.

Units SI; every stress and normal strain in the outputs is compression-positive.
Shear strains follow docs/CONVENTIONS.md (gamma_xy = F[1,0], u_y along x, etc.).
"""
from studies.campaign1.cli import build_parser, configs_from_args, main, resolve_paths, run_script
from studies.campaign1.config import (CAMPAIGN, E_BASES, E_TOLERANCE, FAMILIES, PARTICLES, QUICK, REFERENCE,
                                      SPECIMEN_SEED, WALL_LAYER, config_identity, path_label,
                                      periodic_e_for_thesis_box, run_config)
from studies.campaign1.measures import COL, COLUMN_NAMES, COLUMNS, PTTracker, measure_row, rose_data
from studies.campaign1.outputs import update_rnde
from studies.campaign1.paths import (GAMMA_SH, I_LIMIT, LIQUEFACTION_P_PA, PATH_KEYS, RAMP_CYCLES,
                                     canonical_path, check_options, deformation_formula, inertial_for,
                                     make_strain_path, max_frequency_hz, path_amplitudes, path_phases,
                                     quick_frequency, unit_max_shear_rate)
from studies.campaign1.run import PathStudy, run_path
from studies.campaign1.specimens import (check_target_specimen, make_simulation, run_specimen,
                                         specimen_void_ratio, target_specimen, target_specimen_file)
from studies.physics.wavepaths import path_family

__all__ = [
    "build_parser", "CAMPAIGN", "canonical_path", "check_options", "check_target_specimen", "COL",
    "COLUMN_NAMES", "COLUMNS", "config_identity", "configs_from_args", "deformation_formula", "E_BASES", "E_TOLERANCE",
    "periodic_e_for_thesis_box", "WALL_LAYER",
    "FAMILIES", "GAMMA_SH", "I_LIMIT", "inertial_for", "LIQUEFACTION_P_PA", "main", "make_simulation",
    "make_strain_path", "max_frequency_hz", "measure_row", "PARTICLES", "path_amplitudes",
    "PATH_KEYS", "path_family", "path_label", "path_phases", "PathStudy", "PTTracker", "QUICK", "quick_frequency",
    "RAMP_CYCLES", "REFERENCE", "resolve_paths", "rose_data", "run_config", "run_path", "run_script",
    "run_specimen", "SPECIMEN_SEED", "specimen_void_ratio", "target_specimen", "target_specimen_file",
    "unit_max_shear_rate", "update_rnde",
]
