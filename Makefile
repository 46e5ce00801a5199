# Two entry points (README): `make benchmark` and `make test`. Needs only python3 and make.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	# the CPU build of torch that lies on this disk, before anything can pull a CUDA build
	$(PY) -m pip install torch==2.13.0
	$(PY) -m pip install -e ".[rl,fast,mpc,test,zoo,scale]"
	touch $(STAMP)

.PHONY: install test benchmark reproduce speed mutation
install: $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q -n auto --dist loadgroup  # pytest-xdist, one worker a core (tests/conftest.py groups the files)

benchmark: $(STAMP)
	$(PY) -m benchmarks.compare --out results/compare

reproduce: $(STAMP)
	$(PY) -m benchmarks.reproduce --out results/reproduce

speed: $(STAMP)
	$(PY) -m benchmarks.speed --out results/speed.json

# Not part of `make test`: mutmut 3 in a scratch copy (build/mutation), one core, niced; docs/testing.md.
# Narrow it: make mutation MUTATION_ARGS="--module bauv_gym/fins.py --tests tests/test_oracle_physics.py"
MUTATION_STAMP := $(VENV)/.mutation-installed
$(MUTATION_STAMP): $(STAMP)
	$(PY) -m pip install -e ".[mutation]"
	touch $(MUTATION_STAMP)

mutation: $(MUTATION_STAMP)
	$(PY) tests/mutation.py $(MUTATION_ARGS)
