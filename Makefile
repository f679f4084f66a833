# strutt — a newcomer needs two targets: `make run` and `make test`.
CARGO ?= cargo
STRUTT := target/release/strutt
CASE ?= reports/cases/baseline.toml

.PHONY: run install test lint bench doc build clean setup-chromium test-slurm python test-python

## build the CLI (release profile: the numerics are heavy)
build:
	$(CARGO) build --release -p strutt-cli --bin strutt

## put `strutt` on the PATH: a copy of the release binary in cargo's bin directory
## ($$CARGO_HOME/bin, default ~/.cargo/bin, where rustup puts cargo itself)
BINDIR ?= $(if $(CARGO_HOME),$(CARGO_HOME),$(HOME)/.cargo)/bin
install: build
	@mkdir -p "$(BINDIR)"
	@install -m 755 $(STRUTT) "$(BINDIR)/strutt"
	@echo "installed: $(BINDIR)/strutt"

## the main job: the article baseline's design report; prints the path of its index.html
run: install
	$(STRUTT) report $(CASE)

## headless Chromium (Debian package) for the HTML report test; the test skips without it
setup-chromium:
	@if command -v chromium >/dev/null 2>&1; then echo "chromium present: $$(command -v chromium)"; \
	else apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium; fi

## the whole workspace's tests (profile test-opt: optimised like release, but no LTO and parallel
## codegen, so the ~40 test binaries link fast; the numbers are the same)
test:
	$(CARGO) test --profile test-opt --workspace
	$(MAKE) test-python

## the Python package `strutt` (crates/strutt-py + python/) built into a virtual environment
## under the checkout, .venv-py/ (nothing outside the checkout changes): pip installs maturin
## and numpy there, maturin builds the extension (profile test-opt) and installs it editable
PYTHON ?= python3
PYVENV := .venv-py
PYBIN := $(PYVENV)/bin
$(PYBIN)/maturin:
	$(PYTHON) -m venv $(PYVENV)
	$(PYBIN)/python -m pip install --quiet --upgrade pip
	$(PYBIN)/python -m pip install --quiet "maturin>=1.5,<2" "numpy>=1.21"

python: $(PYBIN)/maturin
	cd python && VIRTUAL_ENV="$(CURDIR)/$(PYVENV)" "$(CURDIR)/$(PYBIN)/maturin" develop --quiet --profile test-opt

## the Python tests (unittest): they compare with the CLI built in the same profile
test-python: python
	$(CARGO) build --profile test-opt -p strutt-cli --bin strutt
	STRUTT_BIN="$(CURDIR)/target/test-opt/strutt" $(PYBIN)/python -m unittest discover -s python/tests -t python -v

## formatting check and clippy with warnings denied
lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --release --workspace --all-targets -- -D warnings

## criterion benchmarks (benches/)
bench:
	$(CARGO) bench --workspace

## API documentation
doc:
	$(CARGO) doc --workspace --no-deps

## sharded map on a real single-node Slurm (as root: installs slurm-wlm and munge, starts
## them on localhost), merged and compared byte for byte with a local run
test-slurm: build
	bash tests/slurm/run.sh

clean:
	$(CARGO) clean
	rm -rf reports/out $(PYVENV) python/strutt/_strutt*.so
