"""Verification suite of the DEM framework (theory checks, engine checks, report).

    /usr/bin/python3 -m verify [CHECK ...] [--json PATH] [--report DIR] [--quick]

Engine-independent modules: restitution_theory, timestep_theory, inertial, isostatic,
wavepaths (the check: wavepaths_check).  ``verify.registry.run_checks(names, quick)`` runs checks from Python.
"""
__all__ = ["registry", "restitution_theory", "timestep_theory", "inertial", "isostatic",
           "wavepaths", "report"]
