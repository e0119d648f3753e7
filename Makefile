# The two commands: `make run` (set up everything, run the main job) and `make test` (set up, run every test).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.cuffguard-installed
# Everything the web build reads (sources, static files, the generator and the schemas it checks against).
WEB_SRC := $(shell find web/src web/static web/scripts -type f) $(wildcard shared/schemas/*.json) shared/keys.json \
           web/build.mjs web/tsconfig.json

.PHONY: run test setup lint chromium clean

run: setup
	$(BIN)/cuffguard run

# Two pytest workers, whole files each (--dist loadfile): a file's module-scoped servers and
# browsers are started once, in one worker; most tests wait on them rather than compute.
test: setup chromium
	$(BIN)/ruff check server tests
	$(BIN)/mypy
	cd web && npm run typecheck
	$(BIN)/python -m pytest -n 2 --dist loadfile

setup: $(STAMP) web/dist/index.html var/cache/.grids

# The balancer's static force grids (the server's 5° one, the tests' 15° one) and the simulated KUKA's
# reach maps over them, built once into var/cache so that no first session waits for them; rebuilt
# (found again when nothing they depend on changed) when the solver's or the robot model's code changes.
var/cache/.grids: $(STAMP) $(shell find server/cuffguard/muscles server/cuffguard/session/grid_cache.py server/cuffguard/session/reach_cache.py server/cuffguard/robotsim -name '*.py')
	$(BIN)/cuffguard muscles build-grid --resolution-deg 5 --robot-reach
	$(BIN)/cuffguard muscles build-grid --resolution-deg 15 --robot-reach
	touch $@

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $@

web/node_modules/.package-lock.json: web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund

web/dist/index.html: web/node_modules/.package-lock.json $(WEB_SRC)
	cd web && npm run build

# Browser tests drive Debian's chromium; install it when it is missing (CI runs as root).
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq chromium; }

lint: setup
	$(BIN)/ruff check server tests
	$(BIN)/mypy
	cd web && npm run typecheck

clean:
	rm -rf $(VENV) web/node_modules web/dist var .pytest_cache
