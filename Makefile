# Each target sets up .venv on first use (or when pyproject.toml changes).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: report test test-slow docs mutation clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

report: $(BIN)/.installed       ## the main job: the validation report in ./report
	$(BIN)/isdref report --out report

# -n: one pytest-xdist worker per core (at most 4), sharing the session's caches (conftest.py);
# --dist loadgroup: the tests of one xdist_group share a worker (tests/conftest.py)
test: $(BIN)/.installed         ## the default test run (< 10 min)
	bash .ci/system-deps
	$(BIN)/python -m pytest -q -n auto --maxprocesses 4 --dist loadgroup

docs: $(BIN)/.installed         ## the documentation in docs/_build/html (warnings are errors)
	MPLBACKEND=Agg MUJOCO_GL=osmesa $(BIN)/sphinx-build -W --keep-going -b html docs docs/_build/html

test-slow: $(BIN)/.installed    ## the long checks marked slow
	$(BIN)/python -m pytest -q -m slow

# MUTANTS: optional mutant-name globs, e.g. MUTANTS='isdref.linear.* isdref.road.*'
mutation: $(BIN)/.installed     ## mutation testing of the physics and study modules (hours; outside CI)
	$(BIN)/python -m pip install -q -e '.[test,mutation]'
	NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/mutmut run --max-children 2 $(MUTANTS) || true
	$(BIN)/python benchmarks/mutation_summary.py > validation/mutation-report.txt
	cat validation/mutation-report.txt

clean:
	rm -rf $(VENV) report docs/_build docs/generated docs/auto_examples
