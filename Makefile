# The two README commands: `make demo` and `make test`. Both set everything up first.
VENV ?= $(or $(MTVIDEO_VENV),.venv)
BIN := $(VENV)/bin
export MTVIDEO_VENV := $(abspath $(VENV))

.PHONY: setup demo test lint bench

setup:
	@bash scripts/setup.sh

demo: setup
	$(BIN)/mtvideo process examples/campus_walk.mp4 --camera examples/campus_walk.camera.json

# Two worker processes, one per core (each test pins one torch thread); a file's tests stay in one
# worker so that its module fixtures (a processed clip, a batch tree) are built once.
TEST_WORKERS ?= 2
test: setup
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

lint: setup
	$(BIN)/ruff check mtvideo tests benchmarks
	$(BIN)/ruff format --check mtvideo tests benchmarks

bench: setup
	$(BIN)/python benchmarks/decode.py
	$(BIN)/python benchmarks/process.py
