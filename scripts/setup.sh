#!/usr/bin/env bash
# Installs everything rsolc needs on Debian 12, as root, and skips what is
# already there: the Debian -dev packages, a virtual environment in .venv
# with the Python dependencies, and rsolc itself (built from this tree).
# Usage: bash scripts/setup.sh [--test]   (--test adds the test tools and
# configures the ctest build in build/cpp)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
want_tests=0
[ "${1:-}" = "--test" ] && want_tests=1

debs=(build-essential cmake ninja-build pkg-config python3 python3-venv python3-dev libeigen3-dev libnlopt-cxx-dev
      libassimp-dev libembree-dev libgtest-dev)
missing=()
for p in "${debs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

py=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$py" -m venv .venv
fi
vpy=.venv/bin/python

# Reinstall only when the package's inputs (or the extras asked for) changed.
stamp=.venv/.rsolc-installed
extras=""
[ "$want_tests" = 1 ] && extras="[test,dev]"
inputs=$( (find cpp python cli data -type f -not -name '*.pyc' | LC_ALL=C sort | xargs sha256sum;
           sha256sum pyproject.toml CMakeLists.txt; echo "$extras") | sha256sum | cut -c1-32)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$inputs" ]; then
  echo "setup: installing Python dependencies and building rsolc"
  "$vpy" -m pip install -q --upgrade pip
  "$vpy" -m pip install -q "scikit-build-core>=0.10" "pybind11>=2.12" "cmake>=3.20" ninja
  # --no-build-isolation: build with the tools just installed, no second download.
  "$vpy" -m pip install -q --no-build-isolation ".$extras"
  echo "$inputs" > "$stamp"
fi

if [ "$want_tests" = 1 ]; then
  PATH="$root/.venv/bin:$PATH" cmake -S . -B build/cpp -G Ninja -DRSOLC_BUILD_PYTHON=OFF \
    -DBUILD_TESTING=ON -DCMAKE_BUILD_TYPE=Release >/dev/null
  PATH="$root/.venv/bin:$PATH" cmake --build build/cpp
fi
