PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test test-fast docs bench clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	$(BIN)/python -m passivearm._warm
	touch $(STAMP)

demo: venv
	$(BIN)/passivearm reproduce --out results

test: venv
	$(BIN)/ruff check src tests examples benchmarks
	MPLBACKEND=Agg $(BIN)/python -m pytest -q --durations=20

# A developer's loop: every test but those marked slow.
test-fast: venv
	MPLBACKEND=Agg $(BIN)/python -m pytest -q -m "not slow"

docs: venv
	MPLBACKEND=Agg $(BIN)/sphinx-build -E -q -W --keep-going -b html docs/sphinx build/docs
	@echo "wrote build/docs/index.html"

bench: venv
	$(BIN)/passivearm bench

clean:
	rm -rf $(VENV) results build src/*.egg-info
