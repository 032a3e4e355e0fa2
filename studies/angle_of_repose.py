"""Angle of repose (thesis 4.3.1): `yade -n -x studies/angle_of_repose.py [options]` or
`/usr/bin/python3 studies/angle_of_repose.py [options]`; `--help` lists them. Under yade-batch the
options come from the table (studies/tables/angle_of_repose.table). The package is studies/repose/."""
from studies.repose.cli import run_script

if __name__ == "__main__":
    run_script()
