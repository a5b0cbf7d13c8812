# Two entry points: `make demo` and `make test`. Each sets up what it needs first
# (system libraries, .venv, the package in editable mode with test extras) and skips
# whatever is already set up.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup test demo clean

setup: $(STAMP)

$(STAMP): pyproject.toml tools/ensure-system-libs.sh
	bash tools/ensure-system-libs.sh
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

test: setup
	bash tools/ensure-system-libs.sh docker-compose iptables
	$(BIN)/python -m pytest $(PYTEST_ARGS)

demo: setup
	bash tools/ensure-system-libs.sh
	$(BIN)/anchoring demo $(DEMO_ARGS)

clean:
	rm -rf $(VENV) build *.egg-info
