# The workbook's commands. Every target first creates .venv and installs everything (tools/setup.sh).
#   make figures   regenerate every figure, table and figures/REPRODUCTION.md (executes all notebooks)
#   make test      unit tests + doctests + every notebook under nbval (fast mode)
#   make lab       JupyterLab on the notebooks
#   make data      regenerate the recorded datasets from the virtual lab (seeded)
#   make bench     speed benchmarks (ratios in one run)
#   make strip     remove outputs from the notebooks before committing
SHELL := /bin/bash
PY    := .venv/bin/python
STAMP := .venv/.installed
NOTEBOOKS := $(filter-out %.part1.ipynb %.part2.ipynb,$(wildcard notebooks/*.ipynb))

.PHONY: setup figures test unit lab data bench strip clean

setup: $(STAMP)

$(STAMP): environment.txt pyproject.toml tools/setup.sh
	bash tools/setup.sh

figures: $(STAMP)
	$(PY) tools/run_notebooks.py $(NOTEBOOKS)
	$(PY) tools/aggregate_scorecard.py

test: $(STAMP)
	FLEXLIB_FAST=1 FLEXLIB_FIGURES_DIR=$(CURDIR)/build/test-figures MPLBACKEND=Agg \
	  $(PY) -m pytest -q -ra tests flexlib --nbval-lax $(NOTEBOOKS)

unit: $(STAMP)
	FLEXLIB_FAST=1 FLEXLIB_FIGURES_DIR=$(CURDIR)/build/test-figures MPLBACKEND=Agg $(PY) -m pytest -q tests flexlib

lab: $(STAMP)
	.venv/bin/jupyter lab notebooks/

data: $(STAMP)
	$(PY) -m flexlib.virtual_lab

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

strip: $(STAMP)
	$(PY) tools/strip_notebooks.py

clean:
	rm -rf build .venv
