#!/usr/bin/env bash
# Create the virtual environment and install bco with its test tools.
# torch goes in first and on its own: a bare `torch` requirement on a machine without it can pull
# a multi-GB CUDA build, while torch==2.13.0 resolves to the CPU wheel kept on the project's
# machines. Where torch is already importable in the venv, it is left alone.
set -euo pipefail
venv="${1:-.venv}"
python3 -m venv "$venv"
py="$venv/bin/python"
if ! "$py" -c "import torch" 2>/dev/null; then
  "$py" -m pip install -q "torch==${BCO_TORCH_VERSION:-2.13.0}"
fi
"$py" -m pip install -q -e ".[dev]"
"$py" -c "import bco, torch; print(f'bco {bco.__version__} with torch {torch.__version__}')"
