"""Campaign 1, Rayleigh-wave paths (RSN = max gamma_zx / max eps_z): `yade studies/rayleigh.py [options]`,
`yade -n -x studies/rayleigh.py [options]` or `/usr/bin/python3 studies/rayleigh.py [options]`
(same options; `--rsn 0 0.25 1 4` are the defaults; `--paths NAME ...` takes any of the nine paths).
Under yade-batch the parameters come from the table (studies/tables/campaign1.table).
Everything is in the package studies/campaign1/; `--help` lists the options."""
from studies.campaign1 import run_script

if __name__ == "__main__":
    run_script("rayleigh")
