#!/usr/bin/env bash
# Idempotent setup: Debian packages, then a CMake Release build into build/.
# Usage: bash scripts/setup.sh            (install + build)
#        SKIP_APT=1 bash scripts/setup.sh (build only)
set -euo pipefail
cd "$(dirname "$0")/.."

PKGS="yade libeigen3-dev voro++-dev pybind11-dev python3-dev python3-numpy python3-scipy \
python3-matplotlib python3-pytest cmake g++ make libomp-dev libgtest-dev lammps liggghts openmpi-bin \
slurm-wlm munge chromium"

if [ "${SKIP_APT:-0}" != "1" ]; then
  missing=""
  for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
  done
  if [ -n "$missing" ]; then
    SUDO=""; [ "$(id -u)" != "0" ] && SUDO="sudo"
    echo "[setup] installing:$missing"
    $SUDO apt-get update -q
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends $missing
  else
    echo "[setup] all Debian packages present"
  fi
fi

# Generic x86-64 code (no -march=native) so the module runs on any machine of this kind.
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
cmake --build build -j2
echo "[setup] built: $(ls build/python/engine_ext/_core*.so 2>/dev/null || true)"

# The one place that makes the packages importable (no sys.path edits in the modules):
# a .pth file in /usr/bin/python3's user site-packages lists this checkout's root (studies,
# verify, bench) and build/python (engine_ext). YADE's interpreter (yade, yade-batch jobs) is
# the same python3.11 and reads it too. It points at the checkout that ran setup last.
ROOT="$(pwd -P)"
SITE="$(/usr/bin/python3 -m site --user-site)"
mkdir -p "$SITE"
printf '%s\n%s\n' "$ROOT" "$ROOT/build/python" > "$SITE/dem_study_framework.pth"
echo "[setup] $SITE/dem_study_framework.pth -> $ROOT"
