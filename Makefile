# Two entry points (README): `make benchmark` and `make test`. Needs only python3 and make.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	# the CPU build of torch that lies on this disk, before anything can pull a CUDA build
	$(PY) -m pip install torch==2.13.0
	$(PY) -m pip install -e ".[rl,fast,mpc,test]"
	touch $(STAMP)

.PHONY: install test benchmark reproduce speed
install: $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

benchmark: $(STAMP)
	$(PY) -m benchmarks.compare --out results/compare

reproduce: $(STAMP)
	$(PY) -m benchmarks.reproduce --out results/reproduce

speed: $(STAMP)
	$(PY) -m benchmarks.speed --out results/speed.json
