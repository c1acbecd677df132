#!/usr/bin/env bash
# The SLURM end-to-end test (tests/slurm.rs) starts its own one-node cluster: munged,
# slurmctld and slurmd from Debian's `slurm-wlm` and `munge` packages. Installs them when
# one of the programs is missing; does nothing (and prints nothing) when all are there.
# Starts no service: the test runs the daemons itself, in a temporary folder. Idempotent.
# Without root or apt-get it only says so: the test then reports itself skipped (and fails
# on CI, where CI=true).
set -euo pipefail
missing=0
for prog in munged slurmctld slurmd sbatch scontrol sinfo; do
  if ! PATH="$PATH:/usr/sbin:/sbin" command -v "$prog" >/dev/null; then
    missing=1
  fi
done
if [ "$missing" -eq 0 ]; then
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null && sudo -n true 2>/dev/null; then
    SUDO="sudo"
  else
    echo "setup: SLURM (slurm-wlm, munge) is missing and installing it needs root; the SLURM test will be skipped" >&2
    exit 0
  fi
fi
if ! command -v apt-get >/dev/null; then
  echo "setup: SLURM (slurm-wlm, munge) is missing and apt-get is not available; the SLURM test will be skipped" >&2
  exit 0
fi
echo "setup: installing slurm-wlm and munge (for the SLURM test's one-node cluster)"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# Debian's maintainer scripts try to start the services; the test starts its own daemons,
# so a refused or failed start (no init system in a container) is no error here.
$SUDO apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
