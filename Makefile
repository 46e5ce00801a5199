# Two entry points (README): `make benchmark` and `make test`. Needs only python3 and make.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
LOCK := requirements/lock.txt
# The CPU build that lies in /opt/wheels; installed before anything else, so that no later step can
# resolve plain `torch` from PyPI (a multi-GB CUDA build with its nvidia-* packages).
TORCH := torch==2.13.0
PYTEST := $(PY) -m pytest -q
XDIST := -n auto --dist loadgroup  # pytest-xdist, one worker a core (tests/conftest.py groups the files)
# pytest exits 5 when the marker selects no test: not a failure while no test carries the marker.
ALLOW_NONE := rc=$$?; [ $$rc -eq 0 ] || { [ $$rc -eq 5 ] && echo "(no test selected)"; } || exit $$rc

# The locked install: every package of the full dev install at the lock's version, then the project
# itself without resolving anything again.
$(STAMP): pyproject.toml $(LOCK)
	python3 -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install $(TORCH)
	$(PY) -m pip install -r $(LOCK)
	$(PY) -m pip install --no-deps -e .
	touch $(STAMP)

.PHONY: install test test-slow test-all test-portable lint lock benchmark reproduce speed mutation
install: $(STAMP)

test: $(STAMP)
	$(PYTEST) $(XDIST) -m "not slow"

test-slow: $(STAMP)
	$(PYTEST) $(XDIST) -m slow; $(ALLOW_NONE)

# Everything: the fast suite, then the slow remainder.
test-all: test test-slow

# The tests marked `portable` under each BLAS kernel family and without numba: their numbers must not move.
PORTABLE_SETTINGS := OPENBLAS_CORETYPE=Haswell OPENBLAS_CORETYPE=SandyBridge OPENBLAS_CORETYPE=Prescott BAUV_GYM_DISABLE_JIT=1
test-portable: $(STAMP)
	@for s in $(PORTABLE_SETTINGS); do \
		echo "== $$s pytest -m portable"; \
		env $$s $(PYTEST) -m portable; $(ALLOW_NONE); \
	done

# `ruff format --check` is left out: the tree is not ruff-formatted (most files would change).
lint: $(STAMP)
	$(PY) -m ruff check .

# Regenerates $(LOCK) on Python 3.11, linux x86_64. pip-compile and not `uv pip compile`: pip-compile
# resolves with pip, so it sees /opt/wheels and pins torch to the CPU build there; uv reads neither pip's
# config nor that folder and would lock PyPI's CUDA torch. Existing pins are kept; move them all with
# `make lock LOCK_ARGS=--upgrade`, or one with LOCK_ARGS="--upgrade-package numpy".
lock:
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install "pip-tools>=7.4,<8"
	$(VENV)/bin/pip-compile --quiet --allow-unsafe --strip-extras --no-emit-index-url --no-emit-find-links \
		--find-links /opt/wheels -c requirements/constraints.txt --extra rl,fast,mpc,test,zoo,scale,dev \
		-o $(LOCK) $(LOCK_ARGS) pyproject.toml
	! grep -iE '^(nvidia-|triton)' $(LOCK)  # a CUDA build of torch got in
	# the local label goes: ==2.13.0 takes the CPU build here and stays installable where /opt/wheels is not
	sed -i 's/^torch==\(.*\)+cpu$$/torch==\1/' $(LOCK)

benchmark: $(STAMP)
	$(PY) -m benchmarks.compare --out results/compare

reproduce: $(STAMP)
	$(PY) -m benchmarks.reproduce --out results/reproduce

speed: $(STAMP)
	$(PY) -m benchmarks.speed --out results/speed.json

# Not part of `make test`: mutmut 3 in a scratch copy (build/mutation), one core, niced; docs/testing.md.
# Narrow it: make mutation MUTATION_ARGS="--module bauv_gym/fins.py --tests tests/test_fins.py"
MUTATION_STAMP := $(VENV)/.mutation-installed
$(MUTATION_STAMP): $(STAMP)
	$(PY) -m pip install -e ".[mutation]"
	touch $(MUTATION_STAMP)

mutation: $(MUTATION_STAMP)
	$(PY) tests/mutation.py $(MUTATION_ARGS)
