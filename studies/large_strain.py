"""Campaign 2: undrained monotonic and cyclic simple shear to 100 % strain (thesis ch. 5).
`yade -n -x studies/large_strain.py --monotonic`, `... --cyclic --amplitude 0.5` (percent);
`--help` for the options. Plain /usr/bin/python3 runs it too; under yade-batch the options come
from the table (studies/tables/large_strain.table). The package is studies/campaign2/."""
from studies.campaign2.cli import run_script

if __name__ == "__main__":
    run_script()
