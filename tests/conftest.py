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
