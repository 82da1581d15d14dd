# Two commands on a fresh machine (README, "Quick start"):
#   make study   the paper's study: every figure and summary.json in out/study
#   make test    the whole test suite: cargo test, then pytest
# Each makes its own virtual environment (.venv) and builds the extension into it. A stamp file
# per install records what was built; the extension is rebuilt only when a source changed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out/study

# Everything a wheel is built from: a change to any of these rebuilds the extension.
SOURCES := $(shell find rust python -type f -not -path '*/__pycache__/*' -not -name '*.so') \
           Cargo.toml Cargo.lock pyproject.toml README.md

.PHONY: venv install test test-rust test-python fuzz study bench lint develop clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

venv: $(BIN)/python

# `pip install .` builds the Rust extension with maturin (release profile) and installs it.
# The study needs only the package; the tests add the `test` extra, lint the `lint` extra.
$(VENV)/.installed-core: $(SOURCES) | $(BIN)/python
	$(BIN)/python -m pip install --quiet .
	touch $@

$(VENV)/.installed-test: $(SOURCES) | $(BIN)/python
	$(BIN)/python -m pip install --quiet ".[test]"
	touch $@ $(VENV)/.installed-core

$(VENV)/.installed-lint: $(SOURCES) | $(BIN)/python
	$(BIN)/python -m pip install --quiet ".[test,lint]"
	touch $@ $(VENV)/.installed-test $(VENV)/.installed-core

install: $(VENV)/.installed-test

# The debug_assert! size checks fire only in the debug profile, so their test runs there too.
test-rust:
	cargo test --release
	cargo test --test debug_asserts

test-python: $(VENV)/.installed-test
	$(BIN)/python -m pytest -q

test: test-rust test-python

# The fuzz targets at their full profile (tests/python/fuzz/conftest.py): 20,000 examples
# each, random, one pytest process per file so that every file reports. `make test` runs the
# same targets at a fixed-seed profile of 300 examples.
FUZZ_FILES := $(wildcard tests/python/fuzz/test_fuzz_*.py)
fuzz: $(VENV)/.installed-test
	@status=0; for f in $(FUZZ_FILES); do \
	  UVMS_OSC_FUZZ_PROFILE=fuzz $(BIN)/python -m pytest -q -p no:cacheprovider \
	    --hypothesis-show-statistics $$f || status=1; \
	done; exit $$status

study: $(VENV)/.installed-core
	$(BIN)/uvms-osc reproduce --out $(OUT)

bench: $(VENV)/.installed-test
	cargo bench --bench eelume
	$(BIN)/python benches/bench.py

# Formatting, clippy on both feature sets, ruff, and the stub of the compiled module.
lint: $(VENV)/.installed-lint
	cargo fmt --check
	cargo clippy --all-targets -- -D warnings
	cargo clippy --all-targets --features python -- -D warnings
	$(BIN)/ruff check python tests benches examples
	$(BIN)/ruff format --check python tests benches examples
	$(BIN)/python -m mypy.stubtest uvms_osc._core

# Quick iteration: build the extension in place (editable) with maturin. Clears the stamps,
# so the next `make test` or `make study` reinstalls from source.
develop: $(VENV)/.installed-lint
	$(BIN)/python -m pip install --quiet "maturin>=1.7,<2"
	$(BIN)/maturin develop --release
	rm -f $(VENV)/.installed-*

clean:
	rm -rf $(VENV) target out
	rm -f python/uvms_osc/_core*.so
