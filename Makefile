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
	@echo "make test       setup, then pytest over each package test/ and tests/ (PYTEST_ARGS='-m integration' etc.)"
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
# Each package's test/ runs as `colcon test --packages-select <pkg>` would (its own pytest run:
# the ament linter tests have the same file names in every package). The three package runs
# are pure Python and CPU-bound: they run side by side (2 cores; each prints when done), then
# tests/ runs alone, since its DDS tests are timing-sensitive. A folder with no test selected
# by PYTEST_ARGS (e.g. -m integration) is fine; with no PYTEST_ARGS it fails.
PACKAGE_TEST_DIRS := quad_msgs_util/test quad_plant/test quad_control/test
test: setup
	@$(ENV) && failed=0 && logs="$$(mktemp -d)" && pids="" && \
	for dir in $(PACKAGE_TEST_DIRS); do \
	  log="$$logs/$${dir%%/*}"; \
	  ( rc=0; python -m pytest -ra $(PYTEST_ARGS) $$dir > "$$log" 2>&1 || rc=$$?; echo $$rc > "$$log.rc" ) & \
	  pids="$$pids $$!"; \
	done; wait $$pids; \
	for dir in $(PACKAGE_TEST_DIRS) tests; do \
	  echo "=== make test: $$dir"; \
	  if [ "$$dir" = tests ]; then rc=0; python -m pytest -ra $(PYTEST_ARGS) tests || rc=$$?; \
	  else log="$$logs/$${dir%%/*}"; cat "$$log"; rc=$$(cat "$$log.rc"); fi; \
	  if [ $$rc -eq 5 ] && [ -n "$(PYTEST_ARGS)" ]; then rc=0; fi; \
	  if [ $$rc -eq 5 ]; then echo "make test: $$dir: pytest collected no tests (exit 5): failing" >&2; fi; \
	  if [ $$rc -ne 0 ]; then echo "make test: $$dir: pytest exit code $$rc" >&2; failed=1; fi; \
	done; rm -rf "$$logs"; exit $$failed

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
