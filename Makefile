# rodsim pipelines.  `make run` and `make test` do all the set-up on a fresh machine.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
TESTSTAMP := $(VENV)/.test-tools-stamp
# pip's own output goes to a log, shown only when it fails (setuptools' editable-install
# banner is not what a first run should shout)
PIPLOG := $(VENV)/pip.log
PIP    = $(BIN)/python -m pip install --quiet --disable-pip-version-check

.PHONY: install kernels run test test-numpy test-portable hostile bench lint clean beam-map ring-map figures docs-figures figures-check

# what a run needs (and its plots); the test and lint tools only for make test and make lint
$(STAMP): pyproject.toml
	@echo "installing rodsim and what it needs into $(VENV) (pip's log: $(PIPLOG))"
	@$(PYTHON) -m venv $(VENV)
	@$(PIP) --upgrade pip > $(PIPLOG) 2>&1 || (cat $(PIPLOG); exit 1)
	@$(PIP) -e '.[plot]' >> $(PIPLOG) 2>&1 || (cat $(PIPLOG); exit 1)
	@touch $(STAMP)

$(TESTSTAMP): $(STAMP)
	@echo "installing the test and lint tools (pip's log: $(PIPLOG))"
	@$(PIP) -e '.[test]' >> $(PIPLOG) 2>&1 || (cat $(PIPLOG); exit 1)
	@touch $(TESTSTAMP)

# the compiled kernels, ahead of time (rodsim.kernels.aot): built once for the kernels' source, two
# modules in parallel; a no-op when they are built for it.  And the modules' bytecode, which
# Python would otherwise compile anew in every process where PYTHONDONTWRITEBYTECODE is set.  Without a C compiler to link them,
# runs use numba's JIT kernels instead (compiled on first use, and cached)
kernels: $(STAMP)
	@$(BIN)/python -m compileall -q rodsim cli  # bytecode, even where PYTHONDONTWRITEBYTECODE
	@$(BIN)/python -m rodsim.kernels.build || echo "the kernels were not built ahead of time" \
	    "(above: why); numba's JIT compiles them on first use instead, about a minute, once"

install: kernels

run: kernels
	$(BIN)/rodsim run configs/default.yaml -o outputs/default

test: kernels $(TESTSTAMP)
	$(BIN)/python -m pytest

# the same suite on the numpy reference backend, less the tests of files, processes and the
# command line, which do not depend on the backend, and those that already run each backend
# by name (the golden cases, the backends' agreement, the cycle's, whose numpy run costs
# 5 min for what its one agreement test checks): make test runs them
NOT_BACKEND := $(addprefix --ignore=tests/,test_processes.py test_edges.py test_outputs.py \
	test_sweep.py test_input.py test_docs.py test_figures.py test_code_shape.py \
	test_golden.py test_backends.py test_layers.py test_api.py test_tutorial.py test_drawing.py \
	test_schema.py test_progress.py test_boundary.py test_aot.py test_honesty.py \
	test_accuracy_request.py test_commands.py test_trust.py test_cycle.py)
test-numpy: kernels $(TESTSTAMP)
	RODSIM_BACKEND=numpy $(BIN)/python -m pytest $(NOT_BACKEND)

# the golden cases and the backend agreement under another code-generation target and BLAS
# kernel: make test runs the kernels built ahead of time for the generic x86-64 model, this
# runs numba's JIT kernels for this machine's own CPU (and checks the two agree): a result
# that holds on one CPU only fails here first
PORTABLE_ENV := RODSIM_KERNELS=jit NUMBA_CACHE_DIR=$(VENV)/numba-host OPENBLAS_CORETYPE=Nehalem
test-portable: kernels $(TESTSTAMP)
	$(PORTABLE_ENV) $(BIN)/python -m pytest tests/test_golden.py tests/test_backends.py \
	    tests/test_stability.py tests/test_aot.py \
	    tests/test_cycle.py::test_the_cycle_is_the_same_on_both_backends

# a hostile user's campaign against the command line (about 180 cases, ~6 min): bad input,
# paths, signals, concurrency, every command and every default of every scene
hostile: kernels $(TESTSTAMP)
	$(BIN)/python tests/hostile/campaign.py

# each benchmark writes docs/bench/*.csv; report.py renders them into the docs
bench: kernels $(TESTSTAMP)
	$(BIN)/python benchmarks/bench_cli.py
	$(BIN)/python benchmarks/bench_api.py
	$(BIN)/python benchmarks/bench_startup.py
	$(BIN)/python benchmarks/bench_marginal.py
	$(BIN)/python benchmarks/bench_compile.py
	$(BIN)/python benchmarks/bench_step.py
	$(BIN)/python benchmarks/bench_precision.py
	$(BIN)/python benchmarks/bench_mesh.py
	$(BIN)/python benchmarks/bench_hard.py
	$(BIN)/python benchmarks/bench_steady.py
	$(BIN)/python benchmarks/bench_boundary.py
	$(BIN)/python benchmarks/bench_cycle.py
	$(BIN)/python benchmarks/bench_figures.py
	$(BIN)/python benchmarks/bench_libraries.py
	$(BIN)/python benchmarks/targets.py
	$(BIN)/python benchmarks/report.py

lint: $(TESTSTAMP)
	$(BIN)/ruff check rodsim cli tests benchmarks
	$(BIN)/ruff format --check rodsim cli tests benchmarks
	$(BIN)/python tests/test_code_shape.py
	$(BIN)/python -m pytest -p no:cacheprovider tests/test_layers.py

clean:
	rm -rf $(VENV) build *.egg-info

# Sweep -> map pipelines (incremental: Make skips what is up to date).
outputs/beam-map/results.csv: configs/beam_map.yaml $(STAMP) | kernels
	$(BIN)/rodsim sweep configs/beam_map.yaml 'light.theta_I=linspace(0.2,1.4,4)' \
	    'light.intensity=-10,-6,6,10' -o outputs/beam-map || test $$? -eq 1

outputs/beam-map/map.png: outputs/beam-map/results.csv
	$(BIN)/rodsim plot outputs/beam-map --map light.theta_I light.intensity -o $@

beam-map: outputs/beam-map/map.png

outputs/ring-map/results.csv: configs/ring_map.yaml $(STAMP) | kernels
	$(BIN)/rodsim sweep configs/ring_map.yaml 'light.theta_I=linspace(0.1,0.5,5)' \
	    'light.intensity=0.3,1,3' -o outputs/ring-map || test $$? -eq 1

outputs/ring-map/map.png: outputs/ring-map/results.csv
	$(BIN)/rodsim plot outputs/ring-map --map light.theta_I light.intensity -o $@

ring-map: outputs/ring-map/map.png

# The paper's figures: configs -> sweeps -> figures, incremental.
FIG  := outputs/figures
DATA := $(FIG)/data
SWEEP = $(BIN)/rodsim sweep
OKFAIL = || test $$? -eq 1
# a figure is redrawn when its data or the code that draws it changes
FIGCODE := $(wildcard rodsim/plots/*.py) rodsim/api/drawing.py

$(DATA)/ring-transient/results.csv: configs/fig_ring.yaml $(STAMP) | kernels
	$(SWEEP) configs/fig_ring.yaml light.theta_I=0.2,0.3 light.intensity=0.5,1,2 \
	    output.shape_every=0.5 -o $(DATA)/ring-transient $(OKFAIL)

$(DATA)/ring-map/results.csv: configs/fig_ring.yaml $(STAMP) | kernels
	$(SWEEP) configs/fig_ring.yaml 'light.theta_I=linspace(0.05,0.85,17)' \
	    light.intensity=0.1,0.3,1,2,3,5 ring.method=steady \
	    -o $(DATA)/ring-map $(OKFAIL)

$(DATA)/ring-profile/results.csv: configs/fig_ring.yaml $(STAMP) | kernels
	$(SWEEP) configs/fig_ring.yaml light.theta_I=0.3 light.intensity=0.1,0.5,1,2 \
	    rod.nodes=101 output.shape_every=30 -o $(DATA)/ring-profile $(OKFAIL)

$(DATA)/beam-transient/results.csv: configs/fig_beam.yaml $(STAMP) | kernels
	$(SWEEP) configs/fig_beam.yaml light.theta_I=pi/4 light.intensity=-20,-10,-6,6,10,20 \
	    time.t_end=15 output.shape_every=0.1 clamped.stop_when_converged=false \
	    -o $(DATA)/beam-transient $(OKFAIL)

$(DATA)/beam-map/results.csv: configs/fig_beam.yaml $(STAMP) | kernels
	$(SWEEP) configs/fig_beam.yaml 'light.theta_I=linspace(0.1,1.5,12)' \
	    light.intensity=-20,-10,-6,-3,3,6,10,20 -o $(DATA)/beam-map $(OKFAIL)

# the boundaries, traced as curves (rodsim boundary), drawn over the grids as their check
BOUNDARY = $(BIN)/rodsim boundary
$(DATA)/beam-boundary-pos/boundary.csv: configs/fig_beam.yaml $(STAMP) | kernels
	$(BOUNDARY) configs/fig_beam.yaml --along 'light.theta_I=linspace(0.05,1.5,30)' --sign + \
	    --rtol 0.02 -o $(DATA)/beam-boundary-pos $(OKFAIL)
$(DATA)/beam-boundary-neg/boundary.csv: configs/fig_beam.yaml $(STAMP) | kernels
	$(BOUNDARY) configs/fig_beam.yaml --along 'light.theta_I=linspace(0.05,1.5,30)' --sign - \
	    --rtol 0.02 -o $(DATA)/beam-boundary-neg $(OKFAIL)
$(DATA)/ring-boundary/boundary.csv: configs/fig_ring.yaml $(STAMP) | kernels
	$(BOUNDARY) configs/fig_ring.yaml --along 'light.intensity=geomspace(0.05,8,20)' --rtol 0.01 \
	    -o $(DATA)/ring-boundary $(OKFAIL)

$(FIG)/ring-distance.png: $(DATA)/ring-transient/results.csv $(FIGCODE)
	$(BIN)/rodsim figure ring-distance $(DATA)/ring-transient -o $@
$(FIG)/ring-velocity.png: $(DATA)/ring-map/results.csv $(FIGCODE)
	$(BIN)/rodsim figure ring-velocity $(DATA)/ring-map -o $@
$(FIG)/ring-profile.png: $(DATA)/ring-profile/results.csv $(FIGCODE)
	$(BIN)/rodsim figure ring-profile $(DATA)/ring-profile -o $@
$(FIG)/beam-midheight.png: $(DATA)/beam-transient/results.csv $(FIGCODE)
	$(BIN)/rodsim figure beam-midheight $(DATA)/beam-transient -o $@
$(FIG)/beam-regime.png: $(DATA)/beam-map/results.csv $(FIGCODE)
	$(BIN)/rodsim figure beam-regime $(DATA)/beam-map -o $@
$(FIG)/beam-diagram.png: $(DATA)/beam-map/results.csv $(DATA)/beam-boundary-pos/boundary.csv \
	    $(DATA)/beam-boundary-neg/boundary.csv $(FIGCODE)
	$(BIN)/rodsim figure beam-diagram $(DATA)/beam-map --boundary $(DATA)/beam-boundary-pos \
	    --boundary $(DATA)/beam-boundary-neg -o $@
$(FIG)/ring-diagram.png: $(DATA)/ring-map/results.csv $(DATA)/ring-boundary/boundary.csv \
	    $(FIGCODE)
	$(BIN)/rodsim figure ring-diagram $(DATA)/ring-map --boundary $(DATA)/ring-boundary -o $@
$(FIG)/ring.gif: $(DATA)/ring-transient/results.csv $(FIGCODE)
	$(BIN)/rodsim plot $(DATA)/ring-transient --run 5 --gif -o $@
$(FIG)/beam.gif: $(DATA)/beam-transient/results.csv $(FIGCODE)
	$(BIN)/rodsim plot $(DATA)/beam-transient --run 4 --gif -o $@

# the longest chains first (the beam's map and its curves), so that two run to the end
FIGURES := $(addprefix $(FIG)/,beam-diagram.png beam-regime.png ring-diagram.png \
	ring-velocity.png beam-midheight.png beam.gif ring-distance.png ring.gif ring-profile.png)

# two at a time: a sweep's workers and a figure's drawing keep both cores busy
figures: kernels
	$(MAKE) --no-print-directory -j2 $(FIGURES)

# docs/figures holds each figure with the table it plots (NAME.csv); figures-check redraws
# them all from the configs and fails on any table that is not the committed one
docs-figures: figures
	mkdir -p docs/figures
	cp $(filter %.png,$(FIGURES)) $(patsubst %.png,%.csv,$(filter %.png,$(FIGURES))) docs/figures/

figures-check: figures
	$(BIN)/python tests/check_figures.py $(FIG)
