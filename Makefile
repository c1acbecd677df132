# The two entry points of the README. Both do the whole set-up first (MuJoCo runtime,
# libclang for qhull's bindgen); the tests also set up the Python venv with rosbags and
# install SLURM (slurm-wlm, munge) for the one-node cluster of tests/slurm.rs.
.PHONY: setup demo test bench

setup:
	./scripts/setup.sh

# Exp 1 of the paper, 50 s simulated, logged to out/exp1.mcap (open it in Foxglove).
# The dev profile optimises every dependency (opt-level 3) and shares its build with
# `make test`; the simulation runs at about 14x real time in it. A cold release build
# (polars) takes about an hour on two cores for little gain here.
demo: setup
	mkdir -p out
	cargo run -- run exp1 --seed 0 --duration 50 --out out/exp1.mcap

test: setup
	./scripts/setup-python.sh
	./scripts/setup-slurm.sh
	cargo test --no-fail-fast

bench: setup
	cargo run -- bench
