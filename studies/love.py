"""Campaign 1, Love-wave paths (AR = max gamma_yz / max gamma_xy): `yade studies/love.py [options]`,
`yade -n -x studies/love.py [options]` or `/usr/bin/python3 studies/love.py [options]`
(same options; `--ar 0.25 1 4` are the defaults; `--paths NAME ...` takes any of the nine paths).
Under yade-batch the parameters come from the table (studies/tables/campaign1.table).
Everything is in the package studies/campaign1/; `--help` lists the options."""
from studies.campaign1 import run_script

if __name__ == "__main__":
    run_script("love")
