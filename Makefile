# Two entry points for a fresh machine: `make demo` and `make test`. Each
# creates .venv if it is missing, installs every dependency (pyproject.toml
# gives the ranges, constraints/newest.txt the exact versions installed),
# builds the Rust extension in release mode, then runs.

PYTHON_BOOTSTRAP ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# Re-install dependencies whenever pyproject.toml or the pins change.
DEPS_STAMP := $(VENV)/.sizer-deps-installed
CONSTRAINTS := constraints/newest.txt

export VIRTUAL_ENV := $(abspath $(VENV))
export PYO3_PYTHON := $(abspath $(PY))
export PATH := $(abspath $(VENV))/bin:$(PATH)
# Every pip run below (maturin develop's included) installs the pinned versions.
export PIP_CONSTRAINT := $(abspath $(CONSTRAINTS))

.PHONY: all demo test build wheel lock browser lint format bench bench-rust fuzz clean

all: test

$(PY):
	$(PYTHON_BOOTSTRAP) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(DEPS_STAMP): pyproject.toml $(CONSTRAINTS) | $(PY)
	$(PY) -m pip install --quiet maturin
	# Installs the package (editable) with its dev dependencies, torch included.
	$(VENV)/bin/maturin develop --release --extras dev
	touch $@

# Rebuild the extension in place; cargo makes this a no-op when nothing changed.
build: $(DEPS_STAMP)
	@# An extension built per CPython version (before the abi3 build) would
	@# shadow _core.abi3.so on import.
	rm -f src/sizer/_core.cpython-*.so
	$(VENV)/bin/maturin develop --release --skip-install --quiet

# The wheel users install: one abi3 wheel for CPython >= 3.10, linked by zig
# against glibc 2.17 (manylinux2014), into dist/.
wheel: $(DEPS_STAMP)
	$(VENV)/bin/maturin build --release --zig --compatibility manylinux2014 --out dist

# Refresh the pins from the working environment (after changing a range).
lock: $(DEPS_STAMP)
	{ sed -n '1,3p' $(CONSTRAINTS); $(PY) -m pip freeze --exclude-editable; } > $(CONSTRAINTS).new
	mv $(CONSTRAINTS).new $(CONSTRAINTS)

# The main job: dress a new subject, parse it, resize its garments to every
# size with the shipped networks; renders, heat maps, viewer.html, summary.md.
demo: build
	$(VENV)/bin/sizer demo --out demo_output

lint: $(DEPS_STAMP)
	cargo fmt --check
	cargo clippy --release --all-targets -- -D warnings
	cargo clippy --release --all-targets --features python -- -D warnings
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# The viewer's browser test needs Chromium: Debian's package, installed here
# when missing and apt can (root); otherwise that test skips and says why.
browser:
	@command -v chromium >/dev/null || command -v chromium-browser >/dev/null || \
	  apt-get install -y -qq --no-install-recommends chromium >/dev/null 2>&1 || \
	  { apt-get update -qq && apt-get install -y -qq --no-install-recommends chromium; } \
	  >/dev/null 2>&1 || \
	  echo "chromium could not be installed: tests/test_viewer.py's browser tests will skip"

test: build lint browser
	cargo test --release
	$(VENV)/bin/mypy src/sizer tests benches training docs
	$(PY) -m mypy.stubtest sizer._core
	@# Two test processes, each test module kept whole on one (its module
	@# fixtures are made once); the shared fixtures are made once per run.
	$(PY) -m pytest -n 2 --dist loadscope

format: $(DEPS_STAMP)
	cargo fmt
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

# Side-by-side timings against peer libraries (installs the `bench` extra).
BENCH_EXTRA = $(PY) -c "import tomllib; print(' '.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['optional-dependencies']['bench']))"

bench: build
	$(PY) -m pip install --quiet $$($(BENCH_EXTRA))
	$(PY) benches/peers.py

bench-rust:
	cargo bench --bench kernels

# The long fuzz run of the mesh readers (docs/errors.md); `make test` runs a
# short one of each.
fuzz: build
	cargo run --release --example fuzz_readers -- --cases 5000000
	SIZER_FUZZ_CASES=50000 $(PY) -m pytest -q tests/test_fuzz_io.py

clean:
	cargo clean
	rm -rf $(VENV) demo_output dist
