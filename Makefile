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

# Each phase prints its wall time (scripts/phase.sh), so a slow step shows in CI's log.
test:
	@./scripts/phase.sh set-up ./scripts/setup.sh
	@./scripts/phase.sh set-up-python ./scripts/setup-python.sh
	@./scripts/phase.sh set-up-slurm ./scripts/setup-slurm.sh
	@./scripts/phase.sh build cargo test --no-fail-fast --no-run
	@./scripts/phase.sh tests cargo test --no-fail-fast

bench: setup
	cargo run -- bench
