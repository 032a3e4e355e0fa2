"""The angle-of-repose calibration scene (thesis section 4.3.1): a filled cylinder lifted off a
base plate under gravity, the heap's angle, the mu_r sweep and its calibration.

    yade -n -x studies/angle_of_repose.py [--campaign 1|2|3] [--mu-rolling X] [--quick|--reference]
    yade -n -x studies/angle_of_repose.py --calibrate --target-deg 30.9
    yade-batch -j 2 studies/tables/angle_of_repose.table studies/angle_of_repose.py

config (modes, scaling, validation), scene (the engine scene), measures (heap profile, angle),
run (the Study on studies.core.runner), outputs, figures, report (sweep, calibration), cli.
"""
