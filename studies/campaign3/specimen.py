"""Campaign 3's two walled specimens, made by campaign 2's procedure (studies.campaign2.specimen:
poured under g between two walls, K0 by the top wall's servo to p' = 100 kPa in the measurement
region, g = 0), monodisperse (d = 1.8 mm) or polydisperse (Toyoura x10, cut at 1.06 mm, D50 by
mass 1.8 mm; studies.campaign2.specimen.poly_diameters), at the thesis's E = 1e9 Pa throughout
(`--pour-young 1e8` names the earlier quick variant that poured at 1e8). Cached with campaign 2's
in results/specimens/walled (one file per recipe, shared), made once under a lock for yade-batch
rows. Also the specimen report the issue asks for: sigma'_v0, K0, Z_m, the
unstable proportion and Z per size class."""
from __future__ import annotations

import numpy as np

from studies.campaign2 import specimen as SP

DEFAULT_CACHE = SP.DEFAULT_CACHE
SIZE_CLASSES_MM = (1.06, 1.38, 1.7, 2.0, 2.4, 5.0)   # the polydisperse classes (lower edges, mm; last: the top)


def walled(cfg, cache=None, quiet=False):
    """(path, Specimen, exact state) of the configuration's specimen, made on first use (in
    DEFAULT_CACHE unless cache is given; read at call time, so that tests can point it elsewhere)."""
    cache = DEFAULT_CACHE if cache is None else cache
    pour = cfg["prep_young_Pa"] if cfg["prep_young_Pa"] != cfg["young_Pa"] else None
    return SP.walled_specimen(cfg["n_particles"], cfg["width_m"], cfg["young_Pa"], cfg["seed"], prep_mu=cfg["prep_mu"],
                              cache=cache, threads=cfg["threads"], quiet=quiet, poly=cfg["specimen"] == "poly",
                              pour_young_Pa=pour)


def size_classes(radii_m):
    """Class index of each particle (by diameter, SIZE_CLASSES_MM) and the class labels."""
    edges = np.asarray(SIZE_CLASSES_MM) * 1e-3
    d = 2 * np.asarray(radii_m)
    idx = np.clip(np.searchsorted(edges, d, side="right") - 1, 0, len(edges) - 2)
    labels = [f"{edges[i] * 1e3:.2f}-{edges[i + 1] * 1e3:.2f} mm" for i in range(len(edges) - 1)]
    return idx, labels


def coordination_by_class(sim):
    """([{size_class, n, share, Z}], overall Z): the mean contact count of each size class, all
    particles (rattlers included) as in the overall Z."""
    r = np.asarray(sim.radii_m)
    cs = sim.contact_stats()
    z = np.asarray(cs["contacts_per_particle"], dtype=float)
    idx, labels = size_classes(r)
    out = []
    for k, lab in enumerate(labels):
        m = idx == k
        if m.any():
            out.append(dict(size_class=lab, n=int(m.sum()), share=float(m.mean()), Z=float(z[m].mean()),
                            unstable_share=float(np.mean(z[m] <= 1))))
    return out, float(cs["Z"])
