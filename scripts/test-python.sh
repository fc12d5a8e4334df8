#!/usr/bin/env bash
# Python package checks: build `gvln` from source into a venv, lint, check the stubs, run pytest.
#
#   bash scripts/test-python.sh            # venv at .venv-ci (created on first run, reused after)
#   GVLN_VENV=/path bash scripts/test-python.sh
#
# The first run installs stable-baselines3, which pulls the CUDA build of torch (~3 GB, ~85 s).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${GVLN_VENV:-.venv-ci}"
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/python" -m pip install -q --upgrade pip
fi
VENV="$(cd "$VENV" && pwd)"
PY="$VENV/bin/python"
# Only installs what is missing (fast when the venv is warm).
"$PY" -m pip install -q maturin numpy gymnasium stable-baselines3 pytest mypy ruff ray trl trimesh pillow

echo "== a textured GLB written by trimesh, imported and rendered by gvln (cargo test, now that trimesh is here)"
GVLN_TEST_PYTHON="$PY" cargo test -q -p gvln-sim --test python_textured_mesh

echo "== cargo test -p gvln-py --lib (the bindings' own Rust tests, linked against this venv's Python)"
PYO3_PYTHON="$PY" cargo test -q -p gvln-py --lib

echo "== pip install ./py (maturin, release build)"
"$PY" -m pip install -q --force-reinstall --no-deps ./py

echo "== ruff"
"$VENV/bin/ruff" check py
"$VENV/bin/ruff" format --check py

echo "== mypy.stubtest gvln._core"
"$PY" -m mypy.stubtest gvln._core --allowlist py/stubtest-allowlist.txt

echo "== mypy (package sources)"
"$PY" -m mypy py/python/gvln --ignore-missing-imports

echo "== pytest"
# Run from a directory without a `gvln` folder so the installed package is imported.
cd py && "$PY" -m pytest tests -q -p no:cacheprovider
