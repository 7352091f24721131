# pa10drake: `make demo` runs the default tour, `make test` the test suite.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT := out

export DRAKE_DEPRECATION_RUNTIME_SEVERITY = error

.PHONY: venv demo test bench soak clean

venv: $(STAMP)

$(STAMP): pyproject.toml setup.py pa10drake/_kernels.c
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(VENV)/bin/pa10drake sim --log $(OUT)/demo.npz --record $(OUT)/demo.html --plot $(OUT)/demo.png

# pytest's exit code 5 (no tests collected) is a failure, not a pass.
test: $(STAMP)
	$(PY) -m pytest -q -ra; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests" >&2; exit 1; fi; \
	exit $$rc

# Per-step cost beside Drake's differential IK, where it goes, scaling,
# hardware real time.
bench: $(STAMP)
	$(PY) benchmarks/step_cost.py
	$(PY) benchmarks/callbacks.py
	$(PY) benchmarks/scaling.py
	$(PY) benchmarks/hardware_realtime.py

# 10,000 random closed-loop examples, ten processes of 1,000 with their own
# seeds; each prints its counts.
soak: $(STAMP)
	for seed in 1 2 3 4 5 6 7 8 9 10; do \
	  PA10_SOAK=1000 PA10_SOAK_SEED=$$seed $(PY) -m pytest -q -s \
	    tests/test_robustness.py -k closed_loop || exit 1; \
	done

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info pa10drake/*.so
