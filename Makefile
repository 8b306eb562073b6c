# The workbook's commands. Every target first creates .venv and installs everything (tools/setup.sh).
#   make figures   regenerate every figure, table and figures/REPRODUCTION.md (executes all notebooks)
#   make test      unit tests + doctests + every notebook under nbval (fast mode)
#   make verify    compare the last make figures (run first if none) with the committed tables (tolerances in
#                  tools/verify_tolerances.toml); prints a reproduction report, exits 1 on a change beyond tolerance
#   make lab       JupyterLab on the notebooks (PORT=8888 by default; works as root and as a user)
#   make browser-test  headless Chromium drives a real JupyterLab through the Paper C explorer
#   make book      the workbook as a static HTML site, build/book/index.html, from the notebooks make figures
#                  executed (runs make figures first if one is missing); offline, Sphinx warnings are errors
#   make book-test link check over build/book (pytest) + headless Chromium through the book (screenshots under
#                  build/book-test/); builds the book first if there is none
#   make benchmark the controller benchmark grid on Dask (results + figures under figures/A/)
#   make data      regenerate the recorded datasets from the virtual lab (seeded)
#   make bench     speed benchmarks (ratios in one run)
#   make strip     remove outputs from the notebooks before committing
SHELL := /bin/bash
PY    := .venv/bin/python
STAMP := .venv/.installed
NOTEBOOKS := $(filter-out %.part1.ipynb %.part2.ipynb,$(wildcard notebooks/*.ipynb))

.PHONY: setup figures verify test unit lab browser-test book book-test benchmark data bench strip clean

setup: $(STAMP)

$(STAMP): environment.txt pyproject.toml tools/setup.sh
	bash tools/setup.sh

# build/figures.stamp (mtime = start of the run) exists only after a complete run; make verify reads it.
figures: $(STAMP)
	@mkdir -p build && rm -f build/figures.stamp && touch build/figures.started
	$(PY) tools/run_notebooks.py $(NOTEBOOKS)
	$(PY) tools/aggregate_scorecard.py
	@cp -p build/figures.started build/figures.stamp

verify: $(STAMP)
	@[ -f build/figures.stamp ] || $(MAKE) figures
	$(PY) tools/verify_figures.py

# Tests run in TEST_WORKERS processes (pytest-xdist), a file per process at a time (--dist loadfile keeps a
# notebook's cells in order in one kernel); the notebooks are named first so the longest files start first. On a
# fresh clone most of the time is numba compiling the model kernels, which the two processes then share.
TEST_WORKERS ?= 2
test: $(STAMP)
	FLEXLIB_FAST=1 FLEXLIB_FIGURES_DIR=$(CURDIR)/build/test-figures MPLBACKEND=Agg \
	  $(PY) -m pytest -q -ra -n $(TEST_WORKERS) --dist loadfile --nbval-lax $(NOTEBOOKS) tests flexlib

unit: $(STAMP)
	FLEXLIB_FAST=1 FLEXLIB_FIGURES_DIR=$(CURDIR)/build/test-figures MPLBACKEND=Agg $(PY) -m pytest -q tests flexlib

PORT ?= 8888
lab: $(STAMP)
	bash tools/lab.sh $(PORT)

browser-test: $(STAMP)
	$(PY) tools/browser_test.py

# make figures first only when an executed notebook is missing; tools/build_book.py refuses stale or incomplete ones
book: $(STAMP)
	@for nb in $(NOTEBOOKS); do [ -f build/notebooks/$$(basename $$nb) ] || { $(MAKE) figures; break; }; done
	$(PY) tools/build_book.py

book-test: $(STAMP)
	@[ -f build/book/index.html ] || $(MAKE) book
	$(PY) -m pytest -q -p no:cacheprovider tests/test_book_links.py
	$(PY) tools/book_test.py

benchmark: $(STAMP)
	MPLBACKEND=Agg $(PY) -m flexlib.studies.benchmark

data: $(STAMP)
	$(PY) -m flexlib.virtual_lab

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

strip: $(STAMP)
	$(PY) tools/strip_notebooks.py

clean:
	rm -rf build .venv
