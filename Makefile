# Two entry points: `make demo` (the main job) and `make test` (lint, types, tests).
# Both create .venv and install the project themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | md5sum | cut -c1-8)
OUT ?= out

.PHONY: demo serve test lint typecheck pytest boundscheck bench bench-avoid bench-generalisation compare-smoke clean venv sysdeps

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install -q -e '.[test]'
	rm -f $(VENV)/.installed-*
	touch $(STAMP)

venv: $(STAMP)

# System packages the tests use: PostgreSQL (a throwaway server per test run) and Chromium (the browser view test).
# Installs only what is missing, and only as root; otherwise those tests skip and say why.
sysdeps:
	@missing=""; \
	ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || missing="$$missing postgresql"; \
	command -v chromium >/dev/null 2>&1 || missing="$$missing chromium"; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing$$missing"; apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q $$missing; \
	  else echo "not root: cannot install$$missing; the tests that need them will skip"; fi; \
	fi

demo: $(STAMP)
	$(BIN)/msf-gcs demo --out $(OUT)

serve: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/msf-gcs serve --sim scenarios/paper-map4.json --db sqlite:///$(OUT)/msf-gcs.db

lint: $(STAMP)
	$(BIN)/ruff check planners msf_gcs vehicle_link sim tests benchmarks examples
	$(BIN)/ruff format --check planners msf_gcs vehicle_link sim tests benchmarks examples

typecheck: $(STAMP)
	$(BIN)/mypy

pytest: $(STAMP) sysdeps
	$(BIN)/python -m pytest -q

test: lint typecheck pytest

# The planner tests once with numba's bounds checking on (issue 13): every kernel compiled afresh with checks into a
# throwaway cache (tens of minutes on 2 cores), so an index out of range is an IndexError, not a silent read.
boundscheck: $(STAMP)
	cache=$$(mktemp -d) && NUMBA_BOUNDSCHECK=1 NUMBA_CACHE_DIR=$$cache $(BIN)/python -m pytest tests/planners -q \
		-p no:cacheprovider --timeout 1800; status=$$?; rm -rf $$cache; exit $$status

bench: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[test,bench,compare]'
	$(BIN)/msf-gcs bench
	nice -n 10 $(BIN)/msf-gcs compare --maps scenarios/paper-map[1-6].json --methods all --seeds 30 --nfe 20000 \
		--workers 2 --out $(OUT)/compare

# the comparison's CI-sized run: 2 maps, 3 seeds, a small budget, every method but the 10 s planners
compare-smoke: $(STAMP)
	$(BIN)/msf-gcs compare --maps scenarios/paper-map1.json scenarios/paper-map4.json --methods fast --seeds 3 \
		--nfe 2000 --workers 2 --out $(OUT)/compare-smoke

# the comparison on fresh maps of the paper's two classes (nothing tuned to six maps): ~40 min on 2 cores
bench-generalisation: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[test,bench,compare]'
	mkdir -p $(OUT)/generalisation
	for kind in paper20 paper50; do for seed in 101 102 103; do \
	  $(BIN)/msf-gcs scenarios random --kind $$kind --seed $$seed --out $(OUT)/generalisation/$$kind-s$$seed.json; \
	done; done
	nice -n 10 $(BIN)/msf-gcs compare --maps $(OUT)/generalisation/paper*.json --methods all --seeds 10 --nfe 20000 \
		--workers 2 --out $(OUT)/generalisation/compare

bench-avoid: $(STAMP)  # the 1000-episode avoidance benchmark (hours on 2 cores)
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	$(BIN)/msf-gcs scenarios generate --seed 2026 --count 1000 --out $(OUT)/suite --workers 2
	$(BIN)/msf-gcs avoid-bench --scenarios $(OUT)/suite --out $(OUT)/avoid-bench --workers 2

clean:
	rm -rf $(VENV) $(OUT) .mypy_cache .ruff_cache .pytest_cache
	find planners sim vehicle_link msf_gcs -name '*.nbi' -o -name '*.nbc' | xargs rm -f  # numba's on-disk cache
