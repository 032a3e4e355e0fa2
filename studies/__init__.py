"""Study layer: specimens, campaign physics and scripts on engine_ext (docs/study_layer.md).

Importable once scripts/setup.sh has installed its .pth (the checkout root and build/python);
studies imports only engine_ext and itself (tests/test_dependencies.py)."""
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]   # right inside YADE too, where a script's __file__ is yade
