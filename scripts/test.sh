#!/usr/bin/env bash
# Lint (ruff, ruff.toml), then run the test suite. Extra arguments go to pytest:
#   scripts/test.sh                  # lint and every test
#   scripts/test.sh --fast           # lint and the tests that start no process or DDS
#                                    # participant (not marked integration), in well under 30 s
#   scripts/test.sh -k kinematics -x
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
cd "$root"
lane=()
if [[ "${1:-}" == "--fast" ]]; then
  shift
  lane=(-m "not integration")
  export USM_TEST_LANE=fast           # property tests on a fifth of their examples
fi
"$root/.venv/bin/ruff" check --quiet .
# Cache bytecode (and pytest's rewritten test modules) between runs, whatever the shell says.
unset PYTHONDONTWRITEBYTECODE
# Two workers: one per core on the reference machine. Each test takes its own
# ROS_DOMAIN_ID (tests/conftest.py), so workers do not see each other.
exec "$root/.venv/bin/python" -m pytest -n "${USM_TEST_WORKERS:-2}" "${lane[@]}" "$@" tests
