# afford-data: `make test` and `make demo` are all a user types on a fresh Debian 12/13 machine.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.setup-stamp
DEMO_OUT ?= out/demo

.PHONY: setup test test-slow lint demo bench clean

setup: $(STAMP)
	@bash scripts/install-system.sh
	@echo "afford-data is installed in $(VENV): run \`source $(VENV)/bin/activate\` (or call $(VENV)/bin/afford) to use afford"

# The venv is rebuilt only when the package's dependencies change.
$(STAMP): pyproject.toml scripts/install-system.sh scripts/fix-cv2.sh
	@bash scripts/install-system.sh
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "afford-data needs Python 3.11 or later")'
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@bash scripts/fix-cv2.sh $(PY)
	@touch $(STAMP)

test: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/pytest

lint: setup
	$(VENV)/bin/ruff check .

test-slow: setup
	$(VENV)/bin/pytest -m slow

demo: setup
	$(VENV)/bin/afford reproduce ridge2009 --quick --out $(DEMO_OUT)

bench: setup
	@for script in bench/bench_*.py; do echo "== $$script"; $(PY) $$script || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
