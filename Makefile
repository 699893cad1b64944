# Set-up and the two everyday commands. Every target installs what it needs first.
#   make repro   build the whole pipeline (dvc repro on params.yaml)
#   make test    run the test suite
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.bco-installed
export PATH := $(abspath $(BIN)):$(PATH)

.PHONY: setup repro test lint bench
setup: $(STAMP)

$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh $(VENV)
	touch $@

repro: $(STAMP)
	dvc repro

test: $(STAMP)
	python -m pytest

lint: $(STAMP)
	ruff check pipeline tests scripts
	ruff format --check pipeline tests scripts
