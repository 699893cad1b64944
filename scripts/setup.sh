#!/usr/bin/env bash
# Create the virtual environment and install bco with its test tools from requirements.lock
# (exact versions and hashes: what CI tests is what a user gets; `make lock` updates it).
# torch goes in first and on its own, at the release of requirements-torch.txt: a bare `torch`
# requirement on a machine without it can pull a multi-GB CUDA build, while that pin resolves
# to the CPU wheel kept on the project's machines (elsewhere,
# PIP_EXTRA_INDEX_URL=https://download.pytorch.org/whl/cpu gives the CPU build). Where torch is
# already importable in the venv, it is left alone; the lock leaves torch out for that reason and
# holds everything else, torch's own dependencies included.
set -euo pipefail
venv="${1:-.venv}"
python3 -m venv "$venv"
py="$venv/bin/python"
if ! "$py" -c "import torch" 2>/dev/null; then
  "$py" -m pip install -q -r requirements-torch.txt
fi
"$py" -m pip install -q --require-hashes -r requirements.lock
"$py" -m pip install -q --no-deps -e .
"$py" -m pip check
"$py" -c "import bco, torch; print(f'bco {bco.__version__} with torch {torch.__version__}')"
