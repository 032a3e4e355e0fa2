"""Where specimens and their search trials live: one SpecimenCache object, passed explicitly to
whatever makes or looks up a specimen (no module-level folders to swap).

- specimens:    specimen files, <specimens>/quick/c<c>_e<e>_n<N>_s<seed>.npz (quick specimens),
                <specimens>/thesis/... (thesis-size), or any file a caller names;
- trial_logs:   one small JSON per cloud key with every trial of the search (the default
                results/specimens/trials/ is committed: a memo of the trials run);
- trial_states: the engine states of the cloud and of each trial (large, git-ignored), so
                re-running a command repeats no simulation.

The default is results/specimens with its trials in results/specimens/trials and the states
in results/tmp/specimen_trials; STUDIES_SPECIMEN_CACHE=DIR moves the trials to DIR/trials and
DIR/states (tests, scratch runs). SpecimenCache.at(DIR) is a self-contained cache in DIR.
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from studies import REPO_ROOT

DEFAULT_SPECIMENS = REPO_ROOT / "results" / "specimens"
ENV = "STUDIES_SPECIMEN_CACHE"


def specimen_name(campaign_no: int, e: float, n: int, seed: int, poly: bool = False) -> str:
    """c<c>[p]_e<e:.3f>_n<N>_s<seed>.npz, the name of a made specimen."""
    return f"c{campaign_no}{'p' if poly else ''}_e{float(e):.3f}_n{int(n)}_s{int(seed)}.npz"


@dataclasses.dataclass(frozen=True)
class SpecimenCache:
    specimens: Path
    trial_logs: Path
    trial_states: Path

    @classmethod
    def default(cls) -> "SpecimenCache":
        env = os.environ.get(ENV)
        if env:
            return cls(DEFAULT_SPECIMENS, Path(env) / "trials", Path(env) / "states")
        return cls(DEFAULT_SPECIMENS, DEFAULT_SPECIMENS / "trials", REPO_ROOT / "results" / "tmp" / "specimen_trials")

    @classmethod
    def at(cls, folder) -> "SpecimenCache":
        """Specimens in `folder`; its trials in folder/trials and folder/states, unless `folder`
        is the default specimen folder (then the default cache)."""
        folder = Path(folder)
        if folder.resolve() == DEFAULT_SPECIMENS.resolve():
            return cls.default()
        return cls(folder, folder / "trials", folder / "states")

    def quick_path(self, campaign_no: int, e: float, n: int, seed: int, poly: bool = False) -> Path:
        return self.specimens / "quick" / specimen_name(campaign_no, e, n, seed, poly)

    def trial_log(self, key: str) -> Path:
        return self.trial_logs / f"{key}.json"

    def trial_state(self, key: str, name: str) -> Path:
        return self.trial_states / key / name
