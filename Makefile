# One entry point for a fresh machine: every target creates the environment first.
PYTHON ?= python3.11
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: install demo test test-fast lint docs docs-check test-web test-dcc blender-extension gallery clean

install: $(STAMP)

# Re-install only when the project's dependencies change.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: install
	$(VENV)/bin/apak demo --out demo_out

# Both lanes, both cores busy; the tests of one module fixture or one packed scene share a worker.
test: lint
	$(VENV)/bin/python -m pytest -q -n 2 --dist loadgroup

# The unit lane only: kernels, builders, loaders and exporters on small arrays.
test-fast: install
	$(VENV)/bin/python -m pytest -q -n 2 tests/unit

# The import contracts, then ruff's lint and format checks.
lint: install
	$(VENV)/bin/lint-imports --no-cache
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# The documentation site, into site/: the pages generated from the schema, the CLI's parsers and the
# benchmark results first, then MkDocs in strict mode (a broken link or a missing page fails).
docs: install
	$(VENV)/bin/python docs/generate.py
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --quiet

# The built site in headless Chromium (Debian: apt install chromium): the index, gallery and how-it-works
# pages show every image, loaded. Needs a browser, so CI leaves it out.
docs-check: docs
	$(VENV)/bin/python docs/check_site.py site

# Every example packed at full resolution on the committed code, alone, one at a time: the README's
# gallery table, docs/gallery_full.json (each row with its commit and machine) and the strips.
gallery: install
	$(VENV)/bin/python examples/make_gallery.py --full

# The animated SVG in a real browser (tests/web): headless Chromium, installed with apt where it is missing.
test-web: install
	command -v chromium >/dev/null 2>&1 || (apt-get update && apt-get install -y chromium)
	$(VENV)/bin/python -m pytest -q -p no:cacheprovider tests/web

# A real DCC client: Blender as a Python module (bpy 4.2, Python 3.11 only; a 500 MB wheel, 1.6 GB
# installed) in its own venv, importing a small packed stage with its own USD importer (tests/dcc/).
# The stage is packed by the main venv in a subprocess, so Blender's USD and usd-core's pxr never
# share a process.
DCC_VENV := .venv-dcc
DCC_STAMP := $(DCC_VENV)/.installed

$(DCC_STAMP):
	$(PYTHON) -m venv $(DCC_VENV)
	$(DCC_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(DCC_VENV)/bin/python -m pip install --quiet bpy==4.2.0 'pytest>=8'
	touch $(DCC_STAMP)

test-dcc: install $(DCC_STAMP)
	APAK_PYTHON=$(abspath $(VENV))/bin/python $(DCC_VENV)/bin/python -m pytest -q -p no:cacheprovider tests/dcc

# The Blender extension (blender/animationpak) as build/animationpak-VERSION.zip for Blender's Install from
# Disk, built and its manifest checked by Blender's own extension tool (`blender --command extension build`),
# which the bpy venv carries.
blender-extension: $(DCC_STAMP)
	mkdir -p build
	tool=$$($(DCC_VENV)/bin/python -c "import bpy, os; print(os.path.join(bpy.utils.system_resource('SCRIPTS'), \
	'addons_core', 'bl_pkg', 'cli', 'blender_ext.py'))") && \
	$(DCC_VENV)/bin/python $$tool build --source-dir blender/animationpak --output-dir build

clean:
	rm -rf $(VENV) .venv-dcc demo_out site
