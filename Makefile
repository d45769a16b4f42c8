# Workspace entry points. Every target that runs code first runs `setup` (idempotent, ~1 s when
# nothing changed). Variables: PYTEST_ARGS (extra pytest arguments), PYTHON (interpreter 3.11).
SHELL := /bin/bash
.SHELLFLAGS := -e -o pipefail -c
.DEFAULT_GOAL := help

ENV := source tools/env.sh
LINT_PATHS := quad_plant quad_control quad_msgs_util tests tools
PYTEST_ARGS ?=

.PHONY: help setup demo test lint bench clean distclean

help:
	@echo "make setup      create .venv (pinned by constraints.txt) and colcon-build the packages"
	@echo "make demo       setup, then tools/demo.sh (paper scenarios into out/)"
	@echo "make test       setup, then pytest over tests/ and quad_msgs_util/test/ (PYTEST_ARGS='-m integration' etc.)"
	@echo "make lint       setup, then ament_flake8 and ament_pep257 over $(LINT_PATHS)"
	@echo "make bench      setup with requirements/bench.txt, then tests/benchmarks/run_all.py"
	@echo "make clean      remove build/ install/ log/ out/ and caches (keeps .venv)"
	@echo "make distclean  clean, and remove .venv"

setup:
	bash tools/bootstrap.sh

demo: setup
	bash tools/demo.sh

# pytest exits 5 when it collected no test: that, like any non-zero code, fails the target.
# On success nothing is printed after pytest's own summary line.
test: setup
	@$(ENV) && rc=0 && python -m pytest -ra $(PYTEST_ARGS) tests quad_msgs_util/test || rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests (exit 5): failing" >&2; fi; \
	if [ $$rc -ne 0 ]; then echo "make test: pytest exit code $$rc" >&2; fi; exit $$rc

lint: setup
	@$(ENV) && rc=0 && \
	{ ament_flake8 --config .flake8 $(LINT_PATHS) || rc=1; } && \
	{ ament_pep257 $(LINT_PATHS) || rc=1; } && \
	echo "make lint: exit code $$rc" && exit $$rc

bench:
	bash tools/bootstrap.sh --bench
	$(ENV) && python tests/benchmarks/run_all.py

clean:
	rm -rf build install log out .pytest_cache .hypothesis
	find . -path ./.venv -prune -o -type d -name __pycache__ -prune -exec rm -rf {} +

distclean: clean
	rm -rf .venv
