# Two commands on a fresh machine: `make run` (the main job) and `make test` (the suite).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
TORCH  := torch==2.13.0
STAMP_RUN  := $(VENV)/.installed-run
STAMP_DEV  := $(VENV)/.installed-dev

.PHONY: run test lint bench clean browser

# Debian's Chromium and ChromeDriver for the viewer's browser test (tests/e2e/test_viewer.py)
BROWSER := /usr/bin/chromium /usr/bin/chromedriver
APT_GET := $(shell [ "$$(id -u)" = 0 ] && echo apt-get || echo sudo apt-get)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# torch first, from the pinned CPU build, so the project's range never pulls a CUDA build
$(STAMP_RUN): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet $(TORCH)
	$(BIN)/pip install --quiet -e .
	touch $@

$(STAMP_DEV): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet $(TORCH)
	$(BIN)/pip install --quiet -e '.[dev,gprmax,bench]'
	touch $@ $(STAMP_RUN)

run: $(STAMP_RUN)
	$(BIN)/scancloud up

lint: $(STAMP_DEV)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

$(BROWSER):
	DEBIAN_FRONTEND=noninteractive $(APT_GET) install -y -q chromium chromium-driver \
	  || { DEBIAN_FRONTEND=noninteractive $(APT_GET) update -q && \
	       DEBIAN_FRONTEND=noninteractive $(APT_GET) install -y -q chromium chromium-driver; }

browser: $(BROWSER)

test: lint browser
	$(BIN)/python -m pytest -q

bench: $(STAMP_RUN)
	$(BIN)/scancloud bench all

clean:
	rm -rf $(VENV) data export .pytest_cache .ruff_cache
