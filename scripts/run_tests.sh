#!/usr/bin/env bash
# Installs what is missing (scripts/setup.sh --test), then runs every test:
# the C++ tests through ctest and the Python tests through pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --test
echo "== lint"
bash scripts/lint.sh
echo "== ctest"
ctest --test-dir build/cpp --output-on-failure
echo "== pytest"
.venv/bin/python -m pytest tests/python
