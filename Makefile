PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: help demo paint test fuzz bench compare lint docs clean

.DEFAULT_GOAL := help

EXTRAS := .[test,bench,dask]

help:  ## list the targets (a bare `make` does this; `make demo` installs and runs the paper's job)
	@grep -E '^[a-z]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([a-z]+):.*## /  make \1\t/' | expand -t 16

$(BIN)/python:
	$(PY) -m venv $(VENV)

# uv (from PyPI) installs the same packages about 2x faster than pip (with their bytecode, which
# pip compiles too: every test subprocess imports them); pip does it where uv cannot
$(STAMP): pyproject.toml | $(BIN)/python
	( $(BIN)/python -m pip install --quiet uv && $(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python -e '$(EXTRAS)' ) \
		|| $(BIN)/python -m pip install --quiet -e '$(EXTRAS)'
	$(BIN)/python -m compileall -q src >/dev/null  # sprayplan's own bytecode (an editable install)
	$(BIN)/python -m sprayplan.warmup  # compile the kernels now, not in a user's run
	touch $(STAMP)

demo: $(STAMP)  ## plan the paper's experiment with the built-in robot and print the summary
	mkdir -p out
	$(BIN)/sprayplan plan scenarios/paper_experiment.yaml --out out/paper_experiment.csv

paint: $(STAMP)  ## plan the panel job (strokes, gun, approach, film), print its summary, report in out/panel
	mkdir -p out
	$(BIN)/sprayplan paint jobs/panel.yaml --out out/panel.csv --report out/panel --json out/panel.json

compare: $(STAMP)  ## every method side by side, HTML report in out/report
	$(BIN)/sprayplan compare scenarios/paper_experiment.yaml --report out/report

test: $(STAMP)  ## the whole test suite, on as many workers as cores (pytest-xdist)
	$(BIN)/python -m compileall -q src >/dev/null  # bytecode for the tests' many subprocesses
	$(BIN)/python -m pytest -q -n auto --dist loadfile --durations=10

fuzz: $(STAMP)  ## 5,000 random paths (worst ratio per limit), every generated part, the slow tests
	SPRAYPLAN_FUZZ_EXAMPLES=5000 $(BIN)/python -m pytest -q -s tests/planning/test_property.py
	SPRAYPLAN_SLOW=1 SPRAYPLAN_PARTS=all $(BIN)/python -m pytest -q -m "slow" tests
	SPRAYPLAN_PARTS=all $(BIN)/python -m pytest -q tests/painting/test_parts.py

bench: $(STAMP)  ## benchmarks against the peers (TOPP-RA, naive film, serial batch, collisions); bench/*.json
	$(BIN)/python bench/run.py
	$(BIN)/python bench/film.py
	$(BIN)/python bench/batch.py
	$(BIN)/python bench/paint.py
	$(BIN)/python bench/parts.py

lint: $(STAMP)  ## ruff (lint and format) over the source, the tests, the benchmarks and the examples
	$(BIN)/python -m ruff check src tests bench examples tools
	$(BIN)/python -m ruff format --check src tests bench examples tools

DOCS_STAMP := $(VENV)/.docs-installed

# the docs extra (mkdocs, mkdocs-material, mkdocstrings) beside sprayplan; not the kernels'
# warm-up: mkdocstrings reads the docstrings from the source without importing it
$(DOCS_STAMP): pyproject.toml | $(BIN)/python
	( $(BIN)/python -m pip install --quiet uv && $(BIN)/uv pip install --quiet --python $(BIN)/python -e '.[docs]' ) \
		|| $(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)  ## the documentation site (docs/, mkdocs.yml) into build/site; a warning fails it
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

clean:  ## remove the venv and the outputs
	rm -rf $(VENV) out build src/*.egg-info
