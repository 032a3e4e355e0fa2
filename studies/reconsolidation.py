"""Campaign 3: reconsolidation after undrained cyclic shear (thesis ch. 6).
`yade -n -x studies/reconsolidation.py --specimen mono` (or poly); `--help` for the options.
Plain /usr/bin/python3 runs it too; under yade-batch the options come from the table
(studies/tables/reconsolidation.table). The package is studies/campaign3/."""
from studies.campaign3.cli import run_script

if __name__ == "__main__":
    run_script()
