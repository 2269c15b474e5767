# Two entry points for a fresh machine: `make demo` and `make test` (see README).
# Both create .venv and install the package with its dev extras on first use.
# `make test` is what CI runs (.ci/run): lint, types, the import contract, the docs site
# and every test, slow ones included. `make test-fast` skips the tests marked slow.
# `make test-load` is `make test` on a busy machine: the tests run beside HOGS (2) CPU
# hogs, killed at the end, pass or fail (the real-time tests must hold under load).
VENV ?= .venv
PY := $(VENV)/bin/python
BIN := $(VENV)/bin
OUT ?= out

.PHONY: setup system-deps demo test test-fast test-load lint typecheck docs bench clean

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $@

setup: $(VENV)/.installed

# Headless Chromium for the real-browser Meshcat tests (Debian package; needs root).
system-deps:
	@if [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  elif command -v sudo >/dev/null; then sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else echo "chromium missing and no root: browser tests will be skipped outside CI"; fi; \
	fi

demo: setup
	$(BIN)/pa-osc simulate pa2_stabilization \
	  --out $(OUT)/pa2_stabilization.npz --plot $(OUT)/pa2_stabilization.png \
	  --html $(OUT)/pa2_stabilization.html

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

typecheck: setup
	$(BIN)/mypy

# The API reference and the pages of docs/ (Sphinx + MyST); any warning fails the build.
# -E rereads every page, so a warning is reported on every run, not only the first.
docs: setup
	$(BIN)/sphinx-build -E -q -W --keep-going -b html docs docs/_build/html
	@echo "open docs/_build/html/index.html"

test: setup system-deps lint typecheck docs
	$(BIN)/pytest -q

HOGS ?= 2
PYTEST_ARGS ?= -q
test-load: setup system-deps lint typecheck docs
	@pids=""; \
	trap 'kill $$pids 2>/dev/null' EXIT INT TERM HUP; \
	for i in $$(seq $(HOGS)); do python3 -c 'while True: pass' & pids="$$pids $$!"; done; \
	echo "test-load: $(HOGS) CPU hogs (pids$$pids); $$(uptime)"; \
	$(BIN)/pytest $(PYTEST_ARGS)

test-fast: setup lint typecheck
	$(BIN)/pytest -q -m "not slow"

bench: setup
	$(BIN)/pa-osc bench

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache docs/_build docs/api
