# One entry point for a fresh machine: every target creates the environment first.
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: install demo test clean

install: $(STAMP)

# Re-install only when the project's dependencies change.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: install
	$(VENV)/bin/apak demo --out demo_out

test: install
	$(VENV)/bin/lint-imports --no-cache
	$(VENV)/bin/python -m pytest -q

clean:
	rm -rf $(VENV) demo_out
