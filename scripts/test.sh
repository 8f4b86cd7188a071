#!/usr/bin/env bash
# Runs the command it is given (by default, and in CI, `cargo test --workspace --all-features
# --locked`) with a one-node Slurm cluster on this machine for app/tests/batch.rs. The
# cluster of scripts/slurm_local.sh is started when it is not running (and stopped at the end),
# or used as it is when it is (and left running). With TAGRASP_SKIP_SLURM=1 no cluster is
# started and the Slurm test is skipped.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ "${TAGRASP_SKIP_SLURM:-}" != 1 ]; then
    if ! bash scripts/slurm_local.sh status; then
        bash scripts/slurm_local.sh start >/dev/null
        trap 'bash scripts/slurm_local.sh stop' EXIT
    fi
    SLURM_CONF=$(bash scripts/slurm_local.sh conf)
    export SLURM_CONF
fi

if [ $# -eq 0 ]; then
    set -- cargo test --workspace --all-features --locked
fi
"$@"
