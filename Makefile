# Two entry points: `make demo` (the main job) and `make test` (lint, types, tests).
# Both create .venv and install the project themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | md5sum | cut -c1-8)
OUT ?= out

.PHONY: demo test lint typecheck pytest bench bench-avoid clean venv

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install -q -e '.[test]'
	rm -f $(VENV)/.installed-*
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/msf-gcs demo --out $(OUT)

lint: $(STAMP)
	$(BIN)/ruff check planners msf_gcs vehicle_link sim tests benchmarks examples
	$(BIN)/ruff format --check planners msf_gcs vehicle_link sim tests benchmarks examples

typecheck: $(STAMP)
	$(BIN)/mypy

pytest: $(STAMP)
	$(BIN)/python -m pytest -q

test: lint typecheck pytest

bench: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	$(BIN)/msf-gcs bench

bench-avoid: $(STAMP)  # the 1000-episode avoidance benchmark (hours on 2 cores)
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	$(BIN)/msf-gcs scenarios generate --seed 2026 --count 1000 --out $(OUT)/suite --workers 2
	$(BIN)/msf-gcs avoid-bench --scenarios $(OUT)/suite --out $(OUT)/avoid-bench --workers 2

clean:
	rm -rf $(VENV) $(OUT) .mypy_cache .ruff_cache .pytest_cache
	find planners sim vehicle_link msf_gcs -name '*.nbi' -o -name '*.nbc' | xargs rm -f  # numba's on-disk cache
