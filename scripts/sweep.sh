#!/usr/bin/env bash
# A parameter study: the Cartesian product of node parameters, lockstep runs in parallel,
# locally or on a Ray cluster, into one table (results.csv) and plots:
#   scripts/sweep.sh SCENARIO --grid NODE.PARAM=V1,V2,... [--grid ...] [--repeat N] --out DIR
#                    [--workers N] [--ray ADDRESS|local] [--keep-bags]
#   scripts/sweep.sh --study studies/FILE.yaml --out DIR [--workers N]
# Started again with the same --out it runs only what is missing. See usm_bringup/sweep.py.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh" >/dev/null
source "$root/scripts/_ros_env.sh"
exec "$root/.venv/bin/usm_sweep" "$@"
