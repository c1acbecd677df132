# The two entry points of the README. Both do the whole set-up first (MuJoCo runtime,
# libclang for qhull's bindgen); the tests also set up the Python venv
# (scripts/requirements-test.txt) and install SLURM (slurm-wlm, munge) for the one-node
# cluster of tests/slurm.rs.
.PHONY: setup demo test bench

setup:
	./scripts/setup.sh

# Exp 1 of the paper, 50 s simulated, logged to out/exp1.mcap (open it in Foxglove).
# The dev profile optimises palpate and every dependency (opt-level 3, no debug info) and
# is the build `make test` makes, so one of the two targets compiles nothing new after the
# other; Exp 1 runs at about 18x real time in it.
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
