"""One engine_ext timing run in its own process (the bench starts one, or two side by side, to
measure the throughput of the process-per-job design that yade-batch uses):

    /usr/bin/python3 -m bench.ext_job SPECIMEN.npz STEPS THREADS REORDER   -> one JSON line
"""
import json
import sys

import numpy as np

from bench.__main__ import engine_run

if __name__ == "__main__":
    pack = dict(np.load(sys.argv[1]))
    res = engine_run(pack["positions_m"], pack["radii_m"], pack["cell_H_m"], int(sys.argv[2]), int(sys.argv[3]),
                     reorder=sys.argv[4] == "1")
    print(json.dumps(dict(pps=res["pps"], wall_s=res["wall_s"])))
