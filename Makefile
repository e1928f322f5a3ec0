# The two commands a newcomer needs: `make run` and `make test` (README). `make bench` prints figures.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
ARGS   ?=

.PHONY: run test test-fast bench dist system-deps firmware clean

# --- Python environment (a venv in .venv, exact versions from the lock files) --------------
$(VENV)/.stamp-run: requirements.lock pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "imuscope needs Python >= 3.11")'
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.lock
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e . 2>/dev/null || \
	  $(PY) -m pip install -q --disable-pip-version-check --no-deps -e .
	touch $@

$(VENV)/.stamp-test: $(VENV)/.stamp-run requirements-dev.lock
	$(PY) -m pip install -q --disable-pip-version-check -r requirements-dev.lock
	touch $@

# --- dashboard packages (three.js, uPlot) from web/package-lock.json -----------------------
web/node_modules/.package-lock.json: web/package-lock.json
	npm ci --prefix web --no-audit --no-fund --loglevel=error

# --- the two commands ---------------------------------------------------------------------
run: $(VENV)/.stamp-run web/node_modules/.package-lock.json
	$(PY) -m gateway $(ARGS)

system-deps:
	bash scripts/install-system-deps.sh

test: system-deps $(VENV)/.stamp-test web/node_modules/.package-lock.json
	$(MAKE) -C firmware
	$(MAKE) -C firmware test
	$(MAKE) -C firmware sim
	npm test --prefix web
	$(PY) -m pytest $(ARGS)

# The loop while developing (README "Tests"): the page's unit tests and every pytest test that is not
# `browser`, `external` (brokers, nginx, simavr, avrdude, the AVR toolchain) or `slow`. CI runs `make test`.
test-fast: $(VENV)/.stamp-test web/node_modules/.package-lock.json
	npm test --prefix web
	$(PY) -m pytest -m "not browser and not external and not slow" $(ARGS)

bench: $(VENV)/.stamp-test web/node_modules/.package-lock.json
	$(PY) -m benchmarks

# --- the package: dist/imuscope-VERSION-py3-none-any.whl and the sdist -------------------------
# The wheel carries the dashboard (the pages and exactly the npm files they load) and the firmware
# images (115200 and 1 Mbaud) in gateway/package_data/ (scripts/bundle_package_data.py); it needs no
# node, npm, make or compiler where it is installed: `pipx install dist/imuscope-*.whl`.
dist: $(VENV)/.stamp-test web/node_modules/.package-lock.json
	$(MAKE) -s -C firmware
	$(MAKE) -s -C firmware BUILD=build/baud1000000 BAUD=1000000
	$(PY) scripts/bundle_package_data.py >/dev/null
	rm -rf dist
	$(PY) -m build --no-isolation --outdir dist . >/dev/null
	@$(PY) -c 'import pathlib; [print(f"{p}: {p.stat().st_size / 1024:.0f} KiB") for p in sorted(pathlib.Path("dist").iterdir())]'

clean:
	rm -rf $(VENV) web/node_modules .pytest_cache dist gateway/package_data
