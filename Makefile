# The two commands of the README's quick start. Each sets up .venv (once) and runs its job.
PY ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed

$(STAMP): pyproject.toml setup.py src/vigia/belief/_native.c src/vigia/belief/_native_kernel.h
	$(PY) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e '.[all,test]'
	touch $(STAMP)

.PHONY: demo test bench fuzz
demo: $(STAMP)
	$(VENV)/bin/vigia demo

test: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/pytest -q -n 2

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(VENV)/bin/python $$b || exit 1; done

# Every reader under mutated input, under a small budget so that no input may take long or much:
# FUZZ_INPUTS inputs (default 100000; counts per reader and outcome in docs/robustness.md).
FUZZ_INPUTS ?= 100000
fuzz: $(STAMP)
	VIGIA_MEMORY_BUDGET=536870912 VIGIA_TIME_BUDGET=0.25 nice -n 10 $(VENV)/bin/python -m \
		vigia.fuzz --inputs $(FUZZ_INPUTS) --defects fuzz-defects --report fuzz-report.json
