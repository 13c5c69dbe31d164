# pathchase: `make test` and `make serve` create .venv and install the project on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# Reinstall only when the project's dependencies change.
STAMP  := $(VENV)/.installed

.PHONY: venv test serve

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e ".[test]"
	touch $@

test: venv
	$(BIN)/python -m pytest -q -n 2

# The REST service does not exist yet: until it lands, `make serve` runs the paper's chase.
serve: venv
	$(BIN)/pathchase run --scenario paper
