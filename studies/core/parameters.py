"""One parameter record per campaign (spec/campaigns.md): particles, contact law, walls and the
consolidation target, with one spelling per quantity everywhere in the study layer:

    diameter_m, density_kg_m3, young_Pa, poisson_nu, mu, restitution, stiffness_ratio,
    mu_rolling, wall_young_Pa, target_Pa

`mu` is Coulomb's coefficient, static and dynamic alike (the thesis uses one value);
`stiffness_ratio` is k_t/k_n; `poisson_nu` is the thesis's Poisson ratio, which the law does
not use. A campaign's loading (strain paths, rates, stops) is in its own package
(studies/campaign1/config.py). Specimen files made before this record wrote the older
names (density_kg_per_m3, E_Pa, nu, mu_s, mu_d, r_k, mu_r, wall_E_Pa); studies.specimen.format
reads both and writes these.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Dict, Optional

import engine_ext as ee

# The Verlet skin of every specimen preparation (studies.specimen, studies.specimen.prepare, the pours of
# campaign 2): 0.15 of the largest diameter, the engine's default when these procedures were
# versioned. The skin decides when the cell wraps positions, hence round-off, and a stress-servoed
# preparation turns round-off into another specimen (K0 0.613 -> 0.593 for the quick e = 0.79
# specimen at 0.05). Pinned, a specimen stays a function of its key alone whatever the engine's
# default (0.05 since issue 13's memory round; docs/performance_history.md, "The skin").
PREPARATION_SKIN_FRACTION = 0.15


@dataclasses.dataclass(frozen=True)
class Campaign:
    campaign: int
    poly: bool
    diameter_m: float          # monodisperse diameter; for poly the D50 by mass
    density_kg_m3: float
    young_Pa: float
    poisson_nu: float          # thesis value; not used by the law (stiffness_ratio sets k_t)
    mu: float
    restitution: float
    stiffness_ratio: float
    mu_rolling: float
    wall_young_Pa: float       # thesis walls (not present in the periodic specimens)
    target_Pa: float           # consolidation target
    on_mean_stress: bool       # True: servo on p'; False: on sigma'_z
    boundary: str

    @property
    def target_label(self) -> str:
        return ("p'" if self.on_mean_stress else "sigma'_z") + f" = {self.target_Pa / 1e3:g} kPa"

    def material(self, mu: Optional[float] = None, mu_rolling: Optional[float] = None):
        """The engine material of this campaign; mu / mu_rolling override the friction (compaction)."""
        m = self.mu if mu is None else mu
        return ee.material(density_kg_m3=self.density_kg_m3, young_Pa=self.young_Pa, restitution=self.restitution,
                           stiffness_ratio=self.stiffness_ratio, mu_static=m, mu_dynamic=m,
                           mu_rolling=self.mu_rolling if mu_rolling is None else mu_rolling)

    def material_record(self) -> Dict[str, Any]:
        """The `material` dict of a specimen file (studies.specimen.format.MATERIAL_KEYS)."""
        return {"density_kg_m3": self.density_kg_m3, "young_Pa": self.young_Pa, "poisson_nu": self.poisson_nu,
                "mu": self.mu, "restitution": self.restitution, "stiffness_ratio": self.stiffness_ratio,
                "mu_rolling": self.mu_rolling, "wall_young_Pa": self.wall_young_Pa}

    def key_record(self) -> Dict[str, Any]:
        """The record as the specimen-trial cache keys hash it. Those keys were made before the
        names were unified; hashing the earlier names keeps the logged trials reusable."""
        d = dataclasses.asdict(self)
        d["r_k"], d["wall_E_Pa"] = d.pop("stiffness_ratio"), d.pop("wall_young_Pa")
        return d


PERIODIC_NOTE_C1 = "periodic cell (RVE, no walls), as this project uses for campaign 1; the thesis used six frictionless walls"
PERIODIC_NOTE_C23 = ("fully periodic cell (no walls, no gravity): the thesis used rigid walls top and bottom and "
                     "gravity pouring; this is the periodic version, K0-consolidated the same way as campaign 1")


def campaign(c: int, poly: bool = False) -> Campaign:
    """The thesis parameters of campaign c (campaigns.md); poly selects the campaign-3 grading."""
    if c == 1:
        if poly:
            raise ValueError("poly: campaign 1 is monodisperse (d = 0.4 mm); --poly applies to campaigns 2 and 3")
        return Campaign(1, False, diameter_m=0.4e-3, density_kg_m3=2667.0, young_Pa=1.0e8, poisson_nu=0.3, mu=0.5,
                        restitution=0.3, stiffness_ratio=1.0, mu_rolling=0.35, wall_young_Pa=1.0e9, target_Pa=100e3,
                        on_mean_stress=True, boundary=PERIODIC_NOTE_C1)
    if c in (2, 3):
        # campaign 3, thesis sigma'_v0: 151.3 kPa monodisperse, 170.2 kPa polydisperse
        target = 100e3 if c == 2 else (170.2e3 if poly else 151.3e3)
        return Campaign(c, poly, diameter_m=1.8e-3, density_kg_m3=2650.0, young_Pa=1.0e9, poisson_nu=0.3, mu=0.5,
                        restitution=0.3, stiffness_ratio=1.0, mu_rolling=0.3, wall_young_Pa=1.0e11, target_Pa=target,
                        on_mean_stress=(c == 2), boundary=PERIODIC_NOTE_C23)
    raise ValueError(f"campaign: must be 1, 2 or 3, found {c!r}")


THESIS = {
    1: {"by_e": {0.79: {"e": 0.79, "K0": 0.54, "n_particles": 16672, "p_kPa": 100.0},
                 0.75: {"e": 0.75, "K0": 0.60, "n_particles": 17053, "p_kPa": 100.0}},
        "note": "thesis ch. 4: 10x10x10 mm, K0-consolidated at p' = 100 kPa, six frictionless walls"},
    2: {"by_e": {}, "p_kPa": 100.0,
        "note": "thesis ch. 5: walls top/bottom, poured under gravity, K0 to p' = 100 kPa; e not given in campaigns.md"},
    3: {"by_e": {}, "sigma_v0_kPa": {"mono": 151.3, "poly": 170.2}, "Zm": {"mono": 4.3, "poly": 4.1},
        "note": "thesis ch. 6: sigma'_v0 and initial Zm as reported"},
}


def thesis_reference(c: int, e_target: Optional[float], poly: bool = False) -> dict:
    """What the thesis reports for campaign c (at e_target where it gives one)."""
    t = THESIS[c]
    out: Dict[str, Any] = {"note": t["note"]}
    if e_target is not None:
        for e_ref, vals in t["by_e"].items():
            if abs(e_ref - e_target) < 1e-9:
                out.update(vals)
    if c == 3:
        kind = "poly" if poly else "mono"
        out["sigma_v0_kPa"] = t["sigma_v0_kPa"][kind]
        out["Zm"] = t["Zm"][kind]
    if c == 2:
        out["p_kPa"] = t["p_kPa"]
    return out
