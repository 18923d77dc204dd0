# aerotact: two commands for a new user (`make demo`, `make test`), plus `make bench`.
# Each target creates .venv when it is missing and (re)installs the package with its dev
# extras only when pyproject.toml changed since the last install (the stamp file).

# The interpreter a new .venv is built with: python3's version, in its fastest build found here
# (a statically linked one, as distributions ship, flies 5-8 % faster than a build through
# libpython.so such as pyenv's default; tools/pick_python.py). `make PYTHON=...` overrides it.
PYTHON ?= $(or $(shell python3 tools/pick_python.py 2>/dev/null),python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test bench clean-venv

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/aerotact demo

# One pytest worker per core (at most 8), a test module on one worker (its module fixtures run once).
# `make test TEST_WORKERS=0` runs the suite in this process.
TEST_WORKERS ?= auto

test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --maxprocesses=8 --dist loadscope

bench: $(STAMP)
	$(BIN)/aerotact bench --json

clean-venv:
	rm -rf $(VENV)
