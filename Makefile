# pipeseam: `make demo` runs the built-in example, `make test` runs the test suite.
# Both create the virtual environment .venv on first use.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv demo test bench lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev,cad,mesh]'
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(PY) examples/demo.py --out out

test: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadgroup --no-loadscope-reorder

bench: $(STAMP)
	$(PY) -m pip install --quiet libigl
	$(PY) benchmarks/bench_core.py
	$(PY) benchmarks/quality_core.py
	$(PY) benchmarks/bench_brep.py

lint: $(STAMP)
	$(VENV)/bin/ruff check pipeseam tests benchmarks examples

clean:
	rm -rf $(VENV) out .pytest_cache
