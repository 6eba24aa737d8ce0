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

test: setup
	$(PY) -m ruff check .
	$(PY) -m pytest -q

lint: setup
	$(PY) -m ruff check .

.PHONY: setup run test lint
