# offboard-vtol: `make test` and `make demo` do all the set-up on a fresh machine.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: test lint demo campaign-demo bench bench-results clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

MAVPROXY := mavproxy==1.8.75

$(STAMP): $(PY) pyproject.toml Makefile
	$(PY) -m pip install -q -e '.[test,plot]'
	$(PY) -m pip install -q --no-deps '$(MAVPROXY)'
	touch $(STAMP)

FOXGLOVE_SCHEMAS := $(VENV)/share/foxglove-schemas

$(FOXGLOVE_SCHEMAS)/VERSION: tools/fetch_foxglove_schemas.sh | $(PY)
	./tools/fetch_foxglove_schemas.sh $(FOXGLOVE_SCHEMAS)

MCAP_JS := $(VENV)/share/mcap-js

$(MCAP_JS)/VERSION: tools/fetch_mcap_js.sh | $(PY)
	./tools/fetch_mcap_js.sh $(MCAP_JS)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy
	$(VENV)/bin/lint-imports

# the in-process tests (lockstep, simulated time) on both cores; then the real processes over
# UDP (`sitl`: fixed loopback ports, timing on the wall clock) one at a time
test: $(STAMP) $(FOXGLOVE_SCHEMAS)/VERSION $(MCAP_JS)/VERSION lint
	$(PY) -m pytest -q -m "not sitl" -n 2 --dist loadfile
	$(PY) -m pytest -q -m sitl

demo: $(STAMP)
	./tools/demo.sh

# the paper's robustness claims as a map: configs/campaigns/paper_robustness.yaml on this machine's
# cores (RUNS=N for fewer runs than the file's 10 000; OUT= for another folder); run again, it flies what is left
RUNS ?=
OUT  ?= out/campaigns/paper_robustness
campaign-demo: $(STAMP)
	$(VENV)/bin/vtol-sim campaign configs/campaigns/paper_robustness.yaml -o $(OUT) --resume $(if $(RUNS),--runs $(RUNS))

bench: $(STAMP)
	$(PY) bench/controller.py
	$(PY) bench/sim.py
	$(PY) bench/sitl.py
	$(PY) bench/lockstep.py
	$(PY) bench/campaign.py

bench-results: $(STAMP)   # the same, and bench/RESULTS.md rewritten with what this machine measured
	BENCH_WRITE=1 $(MAKE) bench

clean:
	rm -rf $(VENV) build *.egg-info
