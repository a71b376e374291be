# Two entry points for a fresh machine (README): `make example` and `make test`. Both set everything up.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEBS   := cmake libosmesa6 libegl1 libegl-mesa0 poppler-utils valgrind wine64 llvm

.PHONY: example test lint setup system-deps install clean geometry

example: install
	$(BIN)/shoulder-fmu example -o renders

test: install
	$(BIN)/pytest -q tests

# Style: ruff (lint and format, pyproject.toml) on the Python, clang-format (.clang-format) on the C; the generated
# geometry_tables.c is left to its generator. Pinned: their output is the style. `make lint FIX=1` rewrites the
# files instead of checking them.
C_SOURCES = $(filter-out %/geometry_tables.c,$(shell git ls-files '*.c' '*.h'))
lint: $(BIN)/python
	@$(BIN)/pip install -q ruff==0.17.7 clang-format==23.1.5
ifdef FIX
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .
	$(BIN)/clang-format -i $(C_SOURCES)
else
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/clang-format --dry-run --Werror $(C_SOURCES)
endif

setup: install

# Debian packages for the FMU build (cmake), off-screen rendering (OSMesa; EGL the fallback), PDF checks (poppler), the FMU memory
# test (valgrind), running its Windows binary (wine64) and reading its Windows and macOS binaries (llvm: llvm-objdump).
system-deps:
	@missing=""; for p in $(DEBS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

# The development install: editable (pyproject.toml), so Python runs this checkout's files and an import of the
# package rebuilds the native core after a C edit. Installed again when the build's configuration changes or a
# Python file is added, moved or removed (the install maps the files it was made with; the stamp lists them). The
# build runs in this environment (--no-build-isolation), which therefore holds pyproject.toml's build requirements.
PYTHON_FILES := find shoulder_fmu adapters -name '*.py' | sort
install: system-deps $(BIN)/python
	@if [ ! -f $(STAMP) ] || [ -n "$$(find pyproject.toml CMakeLists.txt -newer $(STAMP))" ] || \
	    [ "$$($(PYTHON_FILES))" != "$$(cat $(STAMP))" ]; then \
	  $(BIN)/python -c 'import tomllib; print(*tomllib.load(open("pyproject.toml", "rb"))["build-system"]["requires"])' \
	    | tr ' ' '\n' > $(VENV)/build-requirements.txt && \
	  $(BIN)/pip install -q -r $(VENV)/build-requirements.txt && \
	  $(BIN)/pip install -q --no-build-isolation --editable ".[test]" && $(PYTHON_FILES) > $(STAMP); \
	fi

# Regenerate the geometry tables from data/ (shoulder_fmu/authoring/geometry.py); the next import rebuilds the core.
geometry: install
	$(BIN)/python -m shoulder_fmu.authoring.geometry --repo $(CURDIR)

clean:
	rm -rf build $(VENV)
