# rodsim pipelines.  `make run` and `make test` do all the set-up on a fresh machine.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: install run test bench lint clean beam-map ring-map

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/rodsim run configs/default.yaml -o outputs/default

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_resolve.py
	$(BIN)/python benchmarks/bench_step.py

lint: $(STAMP)
	$(BIN)/ruff check rodsim cli tests benchmarks
	$(BIN)/ruff format --check rodsim cli tests benchmarks

clean:
	rm -rf $(VENV) build *.egg-info

# Sweep -> map pipelines (incremental: Make skips what is up to date).
outputs/beam-map/results.csv: configs/beam_map.yaml $(STAMP)
	$(BIN)/rodsim sweep configs/beam_map.yaml 'light.theta_I=linspace(0.2,1.4,4)' \
	    'light.intensity=-10,-6,6,10' -o outputs/beam-map || test $$? -eq 1

outputs/beam-map/map.png: outputs/beam-map/results.csv
	$(BIN)/rodsim plot outputs/beam-map --map light.theta_I light.intensity -o $@

beam-map: outputs/beam-map/map.png

outputs/ring-map/results.csv: configs/ring_map.yaml $(STAMP)
	$(BIN)/rodsim sweep configs/ring_map.yaml 'light.theta_I=linspace(0.1,0.5,5)' \
	    'light.intensity=0.3,1,3' -o outputs/ring-map || test $$? -eq 1

outputs/ring-map/map.png: outputs/ring-map/results.csv
	$(BIN)/rodsim plot outputs/ring-map --map light.theta_I light.intensity -o $@

ring-map: outputs/ring-map/map.png
