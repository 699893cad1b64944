#!/usr/bin/env bash
# Create the virtual environment and install bco with its test tools from requirements.lock
# (exact versions and hashes: what CI tests is what a user gets; `make lock` updates it).
# The installer is uv (its release in requirements-uv.txt, installed into the venv by pip):
# it fetches and unpacks in parallel what pip does one package after another, the same
# packages from the same hashes, in a fraction of the set-up time. Set BCO_INSTALLER=pip to
# install with pip alone.
# torch goes in first and on its own, at the release of requirements-torch.txt: a bare `torch`
# requirement on a machine without it can pull a multi-GB CUDA build, while that pin resolves
# to the CPU wheel kept on the project's machines (pip's find-links, which uv is given too;
# elsewhere, PIP_EXTRA_INDEX_URL=https://download.pytorch.org/whl/cpu gives the CPU build).
# Where torch is already importable in the venv, it is left alone; the lock leaves torch out for
# that reason and holds everything else, torch's own dependencies included (so the lock goes in
# with --no-deps, and the check at the end proves it complete).
set -euo pipefail
venv="${1:-.venv}"
installer="${BCO_INSTALLER:-uv}"
if [ "$installer" != uv ] && [ "$installer" != pip ]; then
  echo "error: BCO_INSTALLER=$installer: use uv (the default) or pip" >&2
  exit 2
fi
python3 -m venv "$venv"
py="$venv/bin/python"
if [ "$installer" = uv ]; then
  "$py" -m pip install -q -r requirements-uv.txt
  links="${PIP_FIND_LINKS:-$("$py" -m pip config get global.find-links 2>/dev/null || true)}"
  export UV_FIND_LINKS="${UV_FIND_LINKS:-$links}"
  if [ -n "${PIP_EXTRA_INDEX_URL:-}" ]; then
    export UV_EXTRA_INDEX_URL="${UV_EXTRA_INDEX_URL:-$PIP_EXTRA_INDEX_URL}"
  fi
  # --compile-bytecode: what pip does by default; without it, where PYTHONDONTWRITEBYTECODE is
  # set, every process compiles torch's sources again on import (seconds per stage).
  install=("$venv/bin/uv" pip install --quiet --compile-bytecode --python "$py")
else
  install=("$py" -m pip install -q)
fi
if ! "$py" -c "import torch" 2>/dev/null; then
  "${install[@]}" -r requirements-torch.txt
fi
"${install[@]}" --require-hashes --no-deps -r requirements.lock
"${install[@]}" --no-deps -e .
"$py" -m pip check
"$py" -c "import bco, torch; print(f'bco {bco.__version__} with torch {torch.__version__}')"
