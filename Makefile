# washout: the two commands that do everything are `make run` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out
# The chain's batch runs are many thin matrix products; BLAS threads only add contention on a
# small machine (1 thread ran the hour-long benchmark 1.5x faster here, docs/benchmarks.md).
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: run test bench install clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/washout experiment --platform irb7600 --out $(OUT)/default

test: $(STAMP)
	$(BIN)/python -m pytest -n 2 tests

bench: $(STAMP)
	$(BIN)/python -m bench

clean:
	rm -rf $(OUT) .pytest_cache
