# Two commands do all the set-up: `make run` and `make test` (see README).
# Each creates its own virtual environment in .venv and installs the package with what it needs;
# the install is redone only when setup.py or package.xml change.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test test-hour lint bench validation-table install bytecode clean

$(BIN)/python:
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "Python 3.11 or newer is needed, found " + sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): setup.py package.xml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[ros,test,bench]'
	@# the default model table now, not at the first start (from the shipped contact table;
	@# the kernels come compiled with the package, else they are compiled here)
	$(BIN)/bogie_sim_node --prepare
	@touch $@

install: $(STAMP) bytecode

# The package's bytecode, written even where PYTHONDONTWRITEBYTECODE is set (as pip writes it
# for a package it installs): an editable install's modules would otherwise be compiled from
# source at every start of a node or a run. Only stale files are rewritten.
bytecode: $(STAMP)
	@$(BIN)/python -m compileall -q bogie_sim_ros

run: $(STAMP) bytecode
	$(BIN)/bogie_sim_node $(ARGS)

lint: $(STAMP)
	$(BIN)/ruff check bogie_sim_ros test

test: $(STAMP) bytecode lint
	$(BIN)/python -m pytest $(PYTEST_ARGS)

# one hour of simulated time of random ordinary commands on every shipped model, zero halts;
# then the property tests' random search (hypothesis, not derandomised)
test-hour: $(STAMP) bytecode
	$(BIN)/python -m pytest -m hour test/test_soak_hour.py $(PYTEST_ARGS)
	HYPOTHESIS_PROFILE=random $(BIN)/python -m pytest test/test_properties.py test/test_kalker.py test/test_creep.py test/test_hertz.py $(PYTEST_ARGS)

bench: $(STAMP) bytecode
	$(BIN)/python -m bogie_sim_ros.benchmarks $(ARGS)

validation-table: $(STAMP)
	$(BIN)/bogie_sim validate --write doc/validation.md

clean:
	rm -rf $(VENV) build install log *.egg-info
