# Set-up and the two everyday commands. Every target installs what it needs first.
#   make repro   run the tool's pipeline (dvc repro: BCO(0), BC, BCO(alpha) on params.yaml),
#                two dvc repro processes side by side
#   make test    run the test suite
#   make study   also the paper's study (dvc repro -P: GAIL, GAIfO, FEM, the report)
#   make sweep   the study's seed sweeps on Ray (bco sweep)
#   make docs    build the docs site into site/ (mkdocs build --strict)
#   make lock    re-resolve requirements.lock from pyproject.toml (newest versions it allows)
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.bco-installed
export PATH := $(abspath $(BIN)):$(PATH)

.PHONY: setup repro study sweep test lint docs bench lock
setup: $(STAMP)

$(STAMP): pyproject.toml requirements.lock requirements-torch.txt requirements-uv.txt scripts/setup.sh
	bash scripts/setup.sh $(VENV)
	touch $@

# Two `dvc repro` processes side by side (scripts/repro.sh says how): same stages, same
# bytes as a plain `dvc repro`, in less time on two cores. REPRO_APART is the domain whose
# chain runs in a process of its own (the longest); REPRO_APART= (empty) runs one plain `dvc repro`.
REPRO_APART ?= ant
# The apart domain's stages that need only its demos run beside the other domains instead.
REPRO_BESIDE ?= bc evaluate-bc
repro: $(STAMP)
	bash scripts/repro.sh "$(REPRO_APART)" $(REPRO_BESIDE)

study: $(STAMP)
	dvc repro -P

# The seed sweeps of paper/params.yaml `sweep:` on Ray (resumable). Ray's servers run in a
# network namespace of their own here (root): only loopback may be reached on these machines.
sweep: $(STAMP)
	dvc repro $(foreach d,cartpole mountaincar reacher ant,demos@$(d))
	unshare -n sh -c 'ip link set lo up; exec bco sweep'

test: $(STAMP)
	python -m pytest -n auto

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 mkdocs build --strict --quiet

lint: $(STAMP)
	ruff check pipeline tests scripts
	ruff format --check pipeline tests scripts

# The lock is platform-specific (Linux x86-64, Python 3.11). torch is installed apart (setup.sh),
# and resolved at requirements-torch.txt's release: its CPU build, so no CUDA packages are locked.
lock: $(STAMP)
	CUSTOM_COMPILE_COMMAND='make lock' pip-compile --upgrade --quiet --extra dev --generate-hashes --strip-extras \
	  --unsafe-package torch --no-emit-find-links --no-emit-index-url \
	  --constraint requirements-torch.txt --output-file requirements.lock pyproject.toml
