#!/usr/bin/env bash
# Creates .venv (Debian's Python 3 with its system packages: numpy, matplotlib, pytest) and
# installs the metabeam package into it, offline, from the release build tree's module.
# Idempotent: an existing .venv is reused and the package reinstalled from the current build.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  /usr/bin/python3 -m venv --system-site-packages .venv
fi
METABEAM_BUILD_DIR="$(pwd)/build/release" \
  .venv/bin/pip install --no-build-isolation --no-index --quiet --force-reinstall --no-deps .
.venv/bin/python -c 'import metabeam; print("python      .venv has metabeam", metabeam.__version__)'
echo "python      use it: .venv/bin/python -c 'import metabeam' (docs/python.md; a study:" \
  ".venv/bin/python examples/python/seed_study.py)"
