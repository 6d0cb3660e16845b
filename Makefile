# The two set-up commands of the README: `make demo` and `make test`.
VENV    := .venv
PY      := $(VENV)/bin/python
PKGS    := tsm_msgs_py tsm_plant tsm_estimator tsm_controller tsm_tools
STAMP   := $(VENV)/.installed
PYTHON  ?= python3

.PHONY: venv demo test bench clean

$(STAMP): requirements.lock $(foreach p,$(PKGS),$(p)/setup.py)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation $(foreach p,$(PKGS),-e ./$(p))
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/tsm-launch --scenario experiment

test: $(STAMP)
	$(VENV)/bin/pytest -q tests

bench: $(STAMP)
	$(PY) benchmarks/sim_speed.py
	$(PY) benchmarks/graph_speed.py --realtime 120
	$(PY) benchmarks/soak.py --duration 3600
	$(PY) benchmarks/analysis_speed.py

clean:
	rm -rf $(VENV) ros2_ws/build ros2_ws/install ros2_ws/log
