"""The packages are importable through the .pth that scripts/setup.sh installs (the checkout
root and build/python); this only checks that it points at this checkout, so that a suite
never runs another checkout's engine or studies."""
from pathlib import Path

import engine_ext
import studies

_ROOT = Path(__file__).resolve().parents[1]
for _mod, _where in ((studies, _ROOT), (engine_ext, _ROOT / "build" / "python")):
    if not Path(_mod.__file__).resolve().is_relative_to(_where.resolve()):
        raise RuntimeError(f"{_mod.__name__} is imported from {_mod.__file__}, not from {_where}: "
                           f"run `bash scripts/setup.sh` in {_ROOT} (it points the .pth at the checkout that runs it)")


# Tests write only to temporary folders: a file under these folders of the checkout that changed
# while the suite ran fails the session. Your own runs writing there at the same time show here
# too; set DEM_TESTS_OWN_RUNS_WRITE_RESULTS=1 while they run (CI, on a clean clone, never does).
_WATCHED = ("results", "studies/tables", "docs")


def _changed_since(t0):
    out = []
    for top in _WATCHED:
        for p in (_ROOT / top).rglob("*"):
            try:
                if p.is_file() and p.stat().st_mtime >= t0:
                    out.append(str(p.relative_to(_ROOT)))
            except FileNotFoundError:      # removed while we looked
                pass
    return sorted(out)


def pytest_sessionstart(session):
    import time
    session.config._dem_t0 = time.time()


def pytest_sessionfinish(session, exitstatus):
    import os
    if os.environ.get("DEM_TESTS_OWN_RUNS_WRITE_RESULTS") or not hasattr(session.config, "_dem_t0"):
        return
    changed = _changed_since(session.config._dem_t0)
    if changed:
        print(f"\nerror: the tests wrote into the checkout ({', '.join(_WATCHED)}): {', '.join(changed[:10])}"
              f"{' ...' if len(changed) > 10 else ''}; tests must write only to temporary folders", flush=True)
        session.exitstatus = 1
