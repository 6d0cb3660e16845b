# The two set-up commands of the README: `make demo` and `make test`.
VENV    := .venv
PY      := $(VENV)/bin/python
PKGS    := tsm_msgs_py tsm_model tsm_plant tsm_estimator tsm_controller tsm_tools
STAMP   := $(VENV)/.installed
PYTHON  ?= python3

.PHONY: venv demo lint test test-quick bench table clean

$(STAMP): requirements.lock $(foreach p,$(PKGS),$(p)/setup.py)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation $(foreach p,$(PKGS),-e ./$(p))
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/tsm-launch --scenario experiment

# ruff (ruff.toml) and mypy (mypy.ini), from the repository root.
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy

# Each package's own tests (what `colcon test` runs) and the stack's in tests/.
TESTS := tests $(foreach p,$(PKGS),$(wildcard $(p)/test))

# Two workers, a test file each at a time (module fixtures stay one per file); then the
# tests marked serial, alone (pytest.ini says which and why), in a pytest run of their
# own, even when the parallel part failed; either fails the target.
PARALLEL := -n 2 --dist loadfile

test: lint
	s=0; $(VENV)/bin/pytest -q $(PARALLEL) -m "not serial" --durations=30 $(TESTS) || s=1; \
	  $(VENV)/bin/pytest -q -m serial --durations=10 $(TESTS) || s=1; exit $$s

test-quick: lint
	s=0; $(VENV)/bin/pytest -q $(PARALLEL) -m "not slow and not serial" $(TESTS) || s=1; \
	  $(VENV)/bin/pytest -q -m "not slow and serial" $(TESTS) || s=1; exit $$s

bench: $(STAMP)
	$(PY) benchmarks/sim_speed.py
	$(PY) benchmarks/sweep_speed.py
	$(PY) benchmarks/graph_speed.py --realtime 120
	$(PY) benchmarks/versus.py --rounds 5 --realtime 60 --analysis 600
	$(PY) benchmarks/publish_cost.py
	$(PY) benchmarks/realtime_scheduling.py --seconds 60
	$(PY) benchmarks/identify_speed.py --draws 2
	d=$$(mktemp -d) && $(PY) benchmarks/soak.py --duration 3600 --bag $$d/soak && \
	  $(PY) benchmarks/analysis_speed.py --bag $$d/soak; s=$$?; rm -rf $$d; exit $$s

# The paper's experiment table from 11 bags, and the README's figures.
TABLE := bags/table
table: $(STAMP)
	rm -rf $(TABLE) $(TABLE)-figures
	$(VENV)/bin/tsm-launch --scenario experiment --seed 1 --trials 5 --bag-dir $(TABLE) --no-progress
	$(VENV)/bin/tsm-launch --scenario experiment-varied --seed 1 --trials 5 --bag-dir $(TABLE) --no-progress
	$(VENV)/bin/tsm-launch --scenario no-compensation --seed 1 --bag $(TABLE)/no-compensation-s1 --no-progress
	$(VENV)/bin/tsm-analyze $(TABLE)/* --check tsm_tools/tsm_tools/limits/paper.yaml --plot $(TABLE)-figures

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/install ros2_ws/log
