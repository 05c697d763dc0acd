# Every target creates or updates .venv from pyproject.toml itself: nothing to install by hand.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
ARGS   ?=

.PHONY: test test-fast table2 initial reach bench peers report clean lint lock

## make initial: the start of each of the 12 initial sets (F_initial, feasibility, every margin), ~20 s
initial: $(STAMP)
	$(PY) -m bench.initial_sets $(ARGS)

## make reach: the lowest reachable palm Z per palm X under the default stack's constraints (docs/results/reach.md, .csv), ~30 s
reach: $(STAMP)
	$(PY) -m bench.reach $(ARGS)

# The exact versions of requirements.lock (docs/reproducibility.md), bench itself editable; LOCK= (empty)
# resolves pyproject.toml's ranges afresh instead (another Python than the lock's 3.11).
LOCK   ?= requirements.lock

$(STAMP): pyproject.toml $(LOCK)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet $(if $(LOCK),-r $(LOCK)) -e ".[test]"
	touch $(STAMP)

## make lock: re-resolve requirements.lock from pyproject.toml (the [test] extra; the newest releases it allows);
## FROM_VENV=1 pins what .venv has installed instead. Then `make test` installs it.
lock: $(STAMP)
	$(PY) -m pip freeze --exclude-editable > $(VENV)/.lock-constraints.txt
	$(PY) -m pip install --quiet --dry-run --ignore-installed --report $(VENV)/.lock-report.json \
	    $(if $(filter 1 true yes,$(FROM_VENV)),-c $(VENV)/.lock-constraints.txt) -e ".[test]"
	$(PY) -c 'import json, sys; head = [l for l in open(sys.argv[2]) if l.startswith("#")] if len(sys.argv) > 2 else []; \
	    pins = sorted((i["metadata"]["name"], i["metadata"]["version"]) for i in json.load(open(sys.argv[1]))["install"]); \
	    open("requirements.lock", "w").write("".join(head) + "".join(f"{n}=={v}\n" for n, v in sorted(pins, key=lambda p: p[0].lower()) if n != "bench"))' \
	    $(VENV)/.lock-report.json $(wildcard requirements.lock)
	@echo "make lock: wrote requirements.lock ($$(grep -c == requirements.lock) pins)"

## make test: make lint, then the test suite on the real stack (MuJoCo, iCub, QP solvers, NLopt)
test: lint
	$(PY) -m pytest -q

## make test-fast: the unit tests only (pytest -m unit: no roll-out, no grid, no subprocess), under 2 minutes;
## make test runs them and the integration tests (the markers: tests/conftest.py, pyproject.toml)
test-fast: $(STAMP)
	$(PY) -m pytest -q -m unit $(ARGS)

## make lint: ruff and mypy on bench/ and plugins/ (configured in pyproject.toml); both run, either fails it
lint: $(STAMP)
	$(VENV)/bin/ruff check bench plugins; ruff=$$?; $(VENV)/bin/mypy bench plugins && exit $$ruff

## make table2: the paper's benchmark (12 initial sets x COBYLA, AGS, CCMA-ES x 30 seeds): runs.csv,
## Table II, Figs. 5-9 and report.md in outputs/table2 (docs/table2.md). Resumable: the same command
## again skips finished runs. QUICK=1: reduced budgets for a first look. ARGS="...": Hydra overrides,
## applied after QUICK's, e.g. ARGS="grid.inits=[r2,all] grid.seeds=5 parallel.n_jobs=2 controller=weighted".
table2: $(STAMP)
	$(PY) -m bench.table2 parallel.exit_with_parent=true $(if $(filter 1 true yes,$(QUICK)),quick=true) $(ARGS)

## make report: the grid's web page, outputs/table2/index.html (Table II beside the paper, the figures, the
## videos of every start and of each optimizer's best and median optimum per set, a page per run), from the
## last grid there; ARGS="out=DIR" for another folder, ARGS="html.videos=false" without videos (docs/rendering.md).
report: $(STAMP)
	$(PY) -m bench.table2.html $(ARGS)

## make bench: wall time of one roll-out against its bare physics, the stages, the QP backends, the peers
bench: $(STAMP)
	$(PY) -m bench.perf $(ARGS)

## make peers: placo's rows of make bench's peer table, in their own .venv-peers (placo's boost wants
## numpy < 2.4, the lock has 2.4): writes outputs/bench/peers.json, which make bench adds to perf.json
PEERS := .venv-peers
peers: $(PEERS)/.installed-stamp
	ROS_PACKAGE_PATH=$$($(PEERS)/bin/python -c 'import icub_models, pathlib; print(pathlib.Path(icub_models.get_model_file("iCubNancy01")).parents[3])') \
	    $(PEERS)/bin/python -m bench.perf.peers $(ARGS)

$(PEERS)/.installed-stamp: pyproject.toml
	$(PYTHON) -m venv $(PEERS)
	$(PEERS)/bin/python -m pip install --quiet --upgrade pip
	$(PEERS)/bin/python -m pip install --quiet -e ".[peers]"
	touch $@

clean:
	rm -rf $(VENV) $(PEERS) outputs multirun
