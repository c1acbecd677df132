# The two entry points of the README. Both do the whole set-up first (MuJoCo runtime,
# libclang for qhull's bindgen); the tests also set up the Python venv with rosbags.
.PHONY: setup demo test bench

setup:
	./scripts/setup.sh

# Exp 1 of the paper, 50 s simulated, logged to out/exp1.mcap (open it in Foxglove).
demo: setup
	mkdir -p out
	cargo run --release -- run exp1 --seed 0 --duration 50 --out out/exp1.mcap

test: setup
	./scripts/setup-python.sh
	cargo test --no-fail-fast

bench: setup
	cargo run --release -- bench
