# The two commands of the README: `make demo` and `make test`.  Each creates .venv when missing.
# `make docs` builds the documentation site strictly (a warning fails it) into site/; `make
# test` builds it too, so that CI checks the docs.
# (`-n 2` on 2 cores: a third worker costs more in contention than it saves, docs/tests.md.
# `--dist loadgroup`: the tests of one `xdist_group`, e.g. the Ray executor's, which share one
# local Ray, run in one pytest worker; every other test is spread as with the default.)
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint docs install clean wheel-check

# (an older .venv may hold pygame over pygame-ce in one `pygame/` folder: pygame-ce only is kept)
# (the exact versions of requirements-lock.txt as constraints; pyproject.toml's ranges otherwise)
$(STAMP): pyproject.toml requirements-lock.txt
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -c requirements-lock.txt -e '.[dev]'
	if $(BIN)/python -m pip show -q pygame 2>/dev/null; then $(BIN)/python -m pip uninstall -y -q pygame && $(BIN)/python -m pip install -q --force-reinstall --no-deps pygame-ce; fi
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/socialdrive reproduce --quick --out results/quick

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet --site-dir site
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup --durations=10

lint: $(STAMP)
	$(BIN)/ruff check .

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site  # (the variable: no end-of-life banner)

clean:
	rm -rf $(VENV) build site *.egg-info src/*.egg-info

# The built wheel installed into a new venv with pyproject.toml's ranges (not the lock), then
# run: what `pip install socialdrive` gives a user (CI runs it after the tests)
wheel-check:
	rm -rf build/wheel-check && mkdir -p build/wheel-check
	$(PY) -m venv build/wheel-check/venv
	build/wheel-check/venv/bin/python -m pip install --quiet torch==2.13.0
	build/wheel-check/venv/bin/python -m pip wheel --quiet --no-deps -w build/wheel-check .
	build/wheel-check/venv/bin/python -m pip install --quiet build/wheel-check/socialdrive-*.whl
	cd build/wheel-check && venv/bin/socialdrive --version
	cd build/wheel-check && venv/bin/python -c "import socialdrive, gymnasium as gym; env = gym.make(socialdrive.ENV_ID); env.reset(seed=0); print('wheel-check: gym.make and reset work')"
	cd build/wheel-check && venv/bin/socialdrive voi --preset us101 --episodes 20 --no-planners > /dev/null && echo "wheel-check: voi ran"
