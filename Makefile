# Two entry points (README): `make demo` runs the default scenario, `make test` runs the tests.
# The interpreter for .venv: Debian's /usr/bin/python3 where it is 3.11 or newer and has venv,
# else python3. Under Debian's build (libpython linked into the executable) the closed-loop
# runs take 3-16 % less time than under this machine's pyenv build (--enable-shared, no
# --enable-optimizations): docs/performance.md, "The interpreter". `make PYTHON=...` picks
# another.
PYTHON ?= $(shell /usr/bin/python3 -c 'import sys, ensurepip; sys.exit(sys.version_info < (3, 11))' \
	2>/dev/null && echo /usr/bin/python3 || echo python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test venv clean clean-cache

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/bench run scenarios/gg_tumble_v1.toml --quiet

test: $(STAMP)
	$(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) logs/*/

# the kernels' machine code (bench/jit.py keys it on the sources; this only frees the space)
clean-cache:
	rm -rf bench/__pycache__/numba
	find bench -path '*/__pycache__/*' \( -name '*.nbi' -o -name '*.nbc' \) -delete
