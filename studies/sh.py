"""Campaign 1, SH-wave paths SHH and SHV: `yade studies/sh.py [options]`,
`yade -n -x studies/sh.py [options]` or `/usr/bin/python3 studies/sh.py [options]`
(same options; `--paths SHH SHV` are the defaults; `--paths NAME ...` takes any of the nine paths).
Under yade-batch the parameters come from the table (studies/tables/campaign1.table).
Everything is in the package studies/campaign1/; `--help` lists the options."""
from studies.campaign1 import run_script

if __name__ == "__main__":
    run_script("sh")
