# Quick start:  make run  (set up + train, small CPU default)   |   make test  (set up + tests)
VENV ?= .venv
PY := $(VENV)/bin/python

$(VENV)/.ready: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e ".[dev]"
	touch $@

setup: $(VENV)/.ready

run: setup
	$(PY) train/run.py

# the suite runs on every core (pytest-xdist), one test file per worker so that module fixtures are built once
test: setup
	$(PY) -m ruff check .
	$(PY) -m pytest -q -n auto --dist loadfile

lint: setup
	$(PY) -m ruff check .

.PHONY: setup run test lint
