# lichtspiel: build and test. `make test` is what CI runs (.ci/run).
PY ?= python3

.PHONY: test test-rust test-python lint install bench fuzz

test: test-rust test-python lint

test-rust:
	cargo test --workspace --exclude lichtspiel-py

install:
	$(PY) -m pip install -q ".[test]"

test-python: install
	$(PY) -m pytest -q tests
	$(PY) -m pytest -q --doctest-modules --pyargs lichtspiel

lint:
	cargo clippy --workspace --all-targets -- -D warnings
	$(PY) -m ruff check python tests bench
	$(PY) -m ruff format --check python tests bench
	$(PY) -m mypy

bench: install
	$(PY) bench/rib_parse.py

fuzz:
	cd fuzz && cargo +nightly fuzz run rib_reader corpus/rib_reader seeds -- -max_total_time=300 -rss_limit_mb=512
