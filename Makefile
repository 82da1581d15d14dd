# Two commands on a fresh machine (README, "Quick start"):
#   make study   the paper's study: every figure and summary.json in out/study
#   make test    the whole test suite: cargo test, then pytest
# Each makes its own virtual environment (.venv) and builds the extension into it.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out/study

.PHONY: venv install test test-rust test-python study bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

venv: $(BIN)/python

# `pip install .` builds the Rust extension with maturin (release profile) and installs it.
install: venv
	$(BIN)/python -m pip install --quiet ".[test]"

test-rust:
	cargo test --release

test-python: install
	$(BIN)/python -m pytest -q

test: test-rust test-python

study: install
	$(BIN)/uvms-osc reproduce --out $(OUT)

bench: install
	cargo bench --bench eelume
	$(BIN)/python benches/bench.py

clean:
	rm -rf $(VENV) target out
