#!/usr/bin/env bash
# Runs the whole suite; fails when pytest ran no test (exit 5) or anything failed.
set -uo pipefail
cd "$(dirname "$0")/.."
export SPM_REQUIRE_ROS=1        # the ROS tests must run: a missing rclpy fails, never skips
python -m pytest -q -p no:cacheprovider -rs "$@" test
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "run_tests: pytest collected no test - treated as a failure" >&2
  exit 1
fi
exit "$rc"
