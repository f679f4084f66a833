# strutt — a newcomer needs two targets: `make run` and `make test`.
CARGO ?= cargo
STRUTT := target/release/strutt
CASE ?= reports/cases/baseline.toml

.PHONY: run test lint bench doc build clean

## build the CLI (release profile: the numerics are heavy)
build:
	$(CARGO) build --release -p strutt-cli --bin strutt

## the main job: simulate the article baseline and write its results
run: build
	$(STRUTT) simulate $(CASE)

## the whole workspace's tests, release profile
test:
	$(CARGO) test --release --workspace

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

clean:
	$(CARGO) clean
	rm -rf reports/out
