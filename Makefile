# Two entry points for a fresh machine: `make demo` and `make test` (see README).
# Both create .venv and install the package with its dev extras on first use.
VENV ?= .venv
PY := $(VENV)/bin/python
BIN := $(VENV)/bin
OUT ?= out

.PHONY: setup system-deps demo test lint typecheck bench clean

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
	$(BIN)/pa-osc simulate configs/scenarios/pa2_stabilization.yaml \
	  --out $(OUT)/pa2_stabilization.npz --plot $(OUT)/pa2_stabilization.png \
	  --html $(OUT)/pa2_stabilization.html

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

typecheck: setup
	$(BIN)/mypy

test: setup system-deps lint typecheck
	$(BIN)/pytest -q

bench: setup
	$(BIN)/pa-osc bench

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
