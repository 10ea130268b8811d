#!/usr/bin/env bash
# Style and type checks: ruff (lint + format), mypy, clang-format.
set -euo pipefail
cd "$(dirname "$0")/.."
py_paths=(python cli tests/python benchmarks scripts)
.venv/bin/ruff check "${py_paths[@]}"
.venv/bin/ruff format --check -q "${py_paths[@]}"
.venv/bin/mypy
cf=.venv/bin/clang-format  # pinned in pyproject (dev), same on every machine
"$cf" --dry-run -Werror cpp/include/rsolc/*.hpp cpp/src/*.cpp python/bindings/*.cpp \
  python/bindings/*.hpp tests/cpp/*.cpp
echo "lint: clean"
