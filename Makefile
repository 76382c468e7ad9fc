# footfall: the two commands of the README are `make demo` and `make test`.
# Both create .venv when it is missing and install the project into it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export PIP_DISABLE_PIP_VERSION_CHECK := 1

.PHONY: demo test bench figures venv clean help browser-deps

help:
	@echo "make demo     set up .venv and run footfall on the default scenario"
	@echo "make test     set up .venv and run the whole test suite"
	@echo "make bench    run the benchmarks in bench/ and write docs/benchmarks.md"
	@echo "make figures  regenerate docs/figures/"

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(PY) pyproject.toml setup.py
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,viz]'
	touch $(STAMP)

# The browser tests drive a real headless Chromium from Debian (no browser downloads).
CHROMIUM := /usr/bin/chromium
$(CHROMIUM):
	@echo "installing Debian's chromium for the browser tests"
	apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium fonts-dejavu-core >/dev/null

browser-deps: $(CHROMIUM)

venv: $(STAMP)

# `footfall warm` compiles the numba kernels once (20-60 s on a fresh clone, about 1 s after),
# so no node, test or benchmark pays the compile inside a timeout.
# The full pipeline live on the default course (config/terrains/demo_course.yaml): broker,
# terrain, planner, gait and the browser viewer; a summary of the walk at the end.
DEMO_ARGS ?=
demo: $(STAMP)
	$(VENV)/bin/footfall warm
	$(VENV)/bin/footfall launch launch/demo.yaml $(DEMO_ARGS) --exit-when-done --summary --linger-s 10

test: $(STAMP) $(CHROMIUM)
	$(VENV)/bin/footfall warm
	$(PY) -m pytest

bench: $(STAMP)
	$(VENV)/bin/footfall warm --quiet
	@set -e; for f in bench/[a-z]*.py; do echo "== $$f"; $(PY) $$f; done

figures: $(STAMP)
	$(VENV)/bin/footfall figures --out docs/figures/

clean:
	rm -rf $(VENV) out build *.egg-info
