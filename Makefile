# pa10drake: `make demo` runs the default tour, `make test` the test suite.
# The newest Python from 3.11 to 3.13 on the PATH (`make PYTHON=...` to choose);
# pip then takes the newest Drake that Python has wheels for (3.11: Drake
# 1.51.1; 3.12 and 3.13: the newest release).
SUPPORTED_PYTHONS := python3.13 python3.12 python3 python3.11
PYTHON ?= $(firstword $(foreach p,$(SUPPORTED_PYTHONS),$(shell $(p) -c \
  'import sys; sys.exit(not (3, 11) <= sys.version_info[:2] <= (3, 13))' \
  >/dev/null 2>&1 && echo $(p))))
VENV ?= .venv
# Extra requirements for the venv, e.g. PIP_EXTRA='drake==1.51.1'.
PIP_EXTRA ?=
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT := out

export DRAKE_DEPRECATION_RUNTIME_SEVERITY = error

.PHONY: venv demo test realtime bench soak clean

venv: $(STAMP)

$(STAMP): pyproject.toml setup.py $(wildcard kernels/*.[ch])
	@test -x $(PY) || test -n "$(PYTHON)" || { echo "make: no Python 3.11, \
	3.12 or 3.13 found on the PATH; install one or pass PYTHON=/path/to/python3.x" >&2; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]' $(PIP_EXTRA)
	@$(PY) -c 'import sys, importlib.metadata as m; print("make: Python", \
	  sys.version.split()[0], "with Drake", m.version("drake"))'
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(VENV)/bin/pa10drake sim --log $(OUT)/demo.npz --record $(OUT)/demo.html --plot $(OUT)/demo.png

# pytest's exit code 5 (no tests collected) is a failure, not a pass.
# `make test` asserts behaviour; the wall-clock measurements (a stop within
# 100 ms, real time over LCM) are `make realtime`, for a quiet machine, one
# test at a time. `make test` runs TEST_WORKERS pytest processes (each
# test file in one of them: pytest-xdist's loadfile).
# PYTEST_ARGS: more of pytest's options, e.g. PYTEST_ARGS='-k gamepad'.
PYTEST_ARGS ?=
TEST_WORKERS ?= 2
define run_pytest
	$(PY) -m pytest -q -ra $(1) $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make: pytest collected no tests" >&2; exit 1; fi; \
	exit $$rc
endef
test: $(STAMP)
	$(call run_pytest,-m "not realtime" -n $(TEST_WORKERS) --dist loadfile)

realtime: $(STAMP)
	$(call run_pytest,-m realtime -s)

# Per-step cost beside Drake's differential IK, where it goes, scaling,
# saturation in the null space, hardware real time.
bench: $(STAMP)
	$(PY) benchmarks/step_cost.py
	$(PY) benchmarks/force_step_cost.py
	$(PY) benchmarks/callbacks.py
	$(PY) benchmarks/scaling.py
	$(PY) benchmarks/saturation.py
	$(PY) benchmarks/hardware_realtime.py

# 10,000 random closed-loop examples, ten processes of 1,000 with their own
# seeds, then 300 random collision worlds in three; each prints its counts.
soak: $(STAMP)
	for seed in 1 2 3 4 5 6 7 8 9 10; do \
	  PA10_SOAK=1000 PA10_SOAK_SEED=$$seed $(PY) -m pytest -q -s \
	    tests/test_robustness.py -k closed_loop || exit 1; \
	done
	for seed in 1 2 3; do \
	  PA10_SOAK=100 PA10_SOAK_SEED=$$seed $(PY) -m pytest -q -s \
	    tests/test_collision.py -k random_worlds || exit 1; \
	done

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info pa10drake/*.so
