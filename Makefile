# Two commands do all set-up: `make run` and `make test`. Each creates .venv on first use,
# installs the pinned dependencies and the package, then does its job. A stamp per
# requirements set means a second call installs nothing unless an input changed.
# `make install` only sets up .venv (what `make run` needs); `make docs` builds the site.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
PIP_INSTALL := $(PIP) install --disable-pip-version-check -q -c constraints.txt
# The package is installed (not editable), as a user gets it: any source change reinstalls it.
PKG_INPUTS := setup.py setup.cfg package.xml constraints.txt $(shell find suspension_sim \
  suspension_control suspension_msgs_py config resource scripts launch -type f -not -name '*.pyc' 2>/dev/null)
RUN_STAMP := $(VENV)/.stamp-run
TEST_STAMP := $(VENV)/.stamp-test
# Foxglove's own decoders (npm, pinned by tests/foxglove/package-lock.json) for
# tests/test_foxglove.py, installed where npm exists; without node that test is skipped.
FOXGLOVE := tests/foxglove
FOXGLOVE_STAMP := $(if $(shell command -v npm 2>/dev/null),$(FOXGLOVE)/node_modules/.stamp-npm)
OUT ?= results
# make test's workers: one test file per worker at a time, each in a ROS domain of its own.
TEST_WORKERS ?= 2

.PHONY: install run test docs bench soak soak-realtime lint clean reference-bags ros-params

install: $(RUN_STAMP)

run: $(RUN_STAMP)
	$(VENV)/bin/suspension experiment --out $(OUT)

# The temporary folders in the checkout, emptied at each start: a base folder of each run's
# own is pytest's advice for concurrent runs (its default, numbered folders in /tmp, are
# shared by every session of the user, and only the newest three are kept).
test: $(TEST_STAMP) $(FOXGLOVE_STAMP)
	$(VENV)/bin/pytest -n $(TEST_WORKERS) --dist loadfile --basetemp=.pytest-tmp

# The ament linters alone (flake8, pep257), as make test runs them.
lint: $(TEST_STAMP)
	$(VENV)/bin/pytest -q -m linter

$(PY):
	$(PYTHON) -m venv $(VENV)

$(RUN_STAMP): requirements.txt $(PKG_INPUTS) | $(PY)
	$(PIP_INSTALL) -r requirements.txt
	$(PIP_INSTALL) --no-deps --no-build-isolation --force-reinstall .
	touch $@

$(TEST_STAMP): requirements-test.txt $(RUN_STAMP)
	$(PIP_INSTALL) -r requirements-test.txt
	touch $@

# No install scripts: every package ships its code (and zstd/lz4 as WebAssembly) ready.
$(FOXGLOVE)/node_modules/.stamp-npm: $(FOXGLOVE)/package.json $(FOXGLOVE)/package-lock.json
	npm ci --prefix $(FOXGLOVE) --ignore-scripts --no-audit --no-fund
	touch $@

# The small bags the tests replay (committed): regenerate after a change of the plant, the
# roads or the controllers' defaults.
reference-bags: $(RUN_STAMP)
	rm -rf bags/random_d_tdannc bags/bump_passive bags/bump_tdannc
	$(VENV)/bin/suspension graph --scenario random_d --controller tdannc --bag bags/random_d_tdannc
	$(VENV)/bin/suspension graph --scenario bump --controller passive --bag bags/bump_passive
	$(VENV)/bin/suspension graph --scenario bump --controller tdannc --bag bags/bump_tdannc

# The generated pages (node graph, ROS tables), then the site into site/ (a broken link fails).
docs: $(TEST_STAMP)
	$(PY) tools/gen_docs.py
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --site-dir site

# config/ros/*.yaml: the nodes' ROS parameter files, generated from config/ (one source).
ros-params: $(TEST_STAMP)
	$(VENV)/bin/python -m suspension_sim.app.ros_params --config-dir config

# Every benchmark script, one after the other (several minutes), into docs/benchmarks.md.
# bench_realtime.py measures the machine's floor with cyclictest (Debian's rt-tests),
# installed here where apt-get may; without it that floor is skipped, with a note.
bench: $(TEST_STAMP)
	@command -v cyclictest >/dev/null || apt-get install -y rt-tests \
	  || (apt-get update && apt-get install -y rt-tests) \
	  || echo 'make bench: cyclictest (rt-tests) not installed: bench_realtime.py skips the floor'
	$(PY) benchmarks/run_all.py --out docs/benchmarks.md --readme README.md

# The soak (hours: 30 minutes of real time, an hour of lockstep, a study of 20,000 runs),
# merged into docs/benchmarks.md beside make bench's figures.
soak: $(TEST_STAMP)
	$(PY) benchmarks/run_all.py --only soak --merge --out docs/benchmarks.md --readme README.md

# The soak's real-time half alone (35 minutes): 30 minutes in real time with the recorder.
soak-realtime: $(TEST_STAMP)
	$(PY) benchmarks/run_all.py --only soak_realtime --merge --out docs/benchmarks.md \
	  --readme README.md

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache site $(FOXGLOVE)/node_modules
