# The study's commands. `make test` sets up .venv from scratch and runs the test suite.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: venv test test-all solve study smoke figures docs reproduce lab mutate mutate-sample bench lint clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --upgrade pip
	$(BIN)/pip install -e '.[dev]'

venv: $(BIN)/python

# the suite in parallel (pytest-xdist: one worker per core); tests that share a module-scoped
# fixture are kept on one worker by their xdist_group mark
XDIST := -n auto --dist loadgroup
test: venv
	$(BIN)/python -m pytest -q $(XDIST)

test-all: venv
	$(BIN)/python -m pytest -q -m '' $(XDIST)

solve: venv
	$(BIN)/python -m dac.solve

# the whole study, end to end (solve, train, sweep, figures); reruns resume
study: venv
	$(BIN)/python -m dac.study experiment=paper

smoke: venv
	$(BIN)/python -m dac.study experiment=smoke

figures: venv
	$(BIN)/python -m dac.report

# every generated table of README.md and docs/ rewritten from the committed results/, then
# the registered figures of docs/figures/ rendered from them (dac.publish; `pages --check`
# and `figures --check` are the checks CI runs)
docs: venv
	$(BIN)/python -m dac.publish pages
	$(BIN)/python -m dac.publish figures

# every experiment the pages cite, from empty, stage by stage (conf/reproduce.yaml), then the
# pages; `make reproduce ARGS=--plan` prints the stages and their estimates, runs nothing
reproduce: venv
	$(BIN)/python -m dac.reproduce $(ARGS)

# JupyterLab on notebooks/ with notebooks/*.py opening as notebooks (jupytext); the notebooks
# read DAC_RESULTS / DAC_FIGURES, else the config's paths (outputs/multirun, outputs/figures
# under DAC_OUTPUTS or the project). Lab settings are kept in .jupyter/ (git-ignored).
LAB_CONFIG := $(CURDIR)/.jupyter
# (as root, e.g. in a container, JupyterLab needs --allow-root: added when `id -u` is 0)
LAB_ROOT := $(if $(filter 0,$(shell id -u)),--allow-root,)
lab: venv
	JUPYTER_CONFIG_DIR=$(LAB_CONFIG) $(BIN)/jupytext-config set-default-viewer python
	JUPYTER_CONFIG_DIR=$(LAB_CONFIG) $(BIN)/jupyter lab $(LAB_ROOT) notebooks

# mutation testing (mutmut, [tool.mutmut] in pyproject.toml; docs/reference/testing.md): every mutant
# of the headline modules against the fast tests that cover it. MUTANTS='dac.sim.metrics*'
# restricts the run to one module; `$(BIN)/mutmut browse` lists the survivors.
MUTANTS ?=
mutate: venv
	$(BIN)/mutmut run $(MUTANTS)
	$(BIN)/mutmut results

# a seeded sample of each module's mutants (docs/reference/testing.md): the per-module kill rates in
# well under an hour here, instead of the many hours of every mutant
mutate-sample: venv
	$(BIN)/python -m benchmarks.diagnostics.mutation_sample run --per-module $(or $(PER_MODULE),40)

bench: venv
	$(BIN)/python benchmarks/speed/bench_vi.py

lint: venv
	$(BIN)/ruff check dac tests benchmarks hydra_plugins
	$(BIN)/lint-imports

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis .jupyter mutants
