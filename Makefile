# Each target sets up .venv on first use (or when pyproject.toml changes).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: report test test-slow mutation clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $@

report: $(BIN)/.installed       ## the main job: the validation report in ./report
	$(BIN)/isdref report --out report

test: $(BIN)/.installed         ## the default test run (< 10 min)
	bash .ci/system-deps
	$(BIN)/python -m pytest -q

test-slow: $(BIN)/.installed    ## the long checks marked slow
	$(BIN)/python -m pytest -q -m slow

# MUTANTS: optional mutant-name globs, e.g. MUTANTS='isdref.linear.* isdref.road.*'
mutation: $(BIN)/.installed     ## mutation testing of the physics and study modules (hours; outside CI)
	$(BIN)/python -m pip install -q -e '.[test,mutation]'
	NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/mutmut run --max-children 2 $(MUTANTS) || true
	$(BIN)/python benchmarks/mutation_summary.py > validation/mutation-report.txt
	cat validation/mutation-report.txt

clean:
	rm -rf $(VENV) report
