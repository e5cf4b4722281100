#!/usr/bin/env bash
# Runs the whole suite (make test), or with pytest arguments a part of it (make check: -m "not slow");
# fails when pytest ran no test (exit 5) or anything failed.  Prints the 15 slowest tests.
set -uo pipefail
cd "$(dirname "$0")/.."
export SPM_REQUIRE_ROS=1        # the ROS tests must run: a missing rclpy fails, never skips
# The core again without the JIT (NUMBA_DISABLE_JIT=1): the kernels as plain Python -
# kinematics, dynamics, PID, plant, metrics, impedance, the contact law and the controllers.
# The closed-loop case studies of test_controllers.py (the `runs` of 3 s each, a minute as
# plain Python) run compiled only (NO_JIT_SKIP); their Python path (compiled=False) is
# compared with the kernel there.  So do the plant's long runs into an end stop and onto a
# plane (1.5 to 9 s of sim each, over a minute as plain Python): test_contact.py's
# test_pure_python_path_equals_the_compiled_one compares their Python path with the compiled
# one step by step (a stiff plane, an end stop).  Only the whole suite (no arguments) has
# this second pass.
CORE_TESTS=(test/test_kinematics.py test/test_dynamics.py test/test_pid.py
            test/test_plant.py test/test_metrics.py test/test_impedance.py
            test/test_contact.py test/test_controllers.py test/test_doctests.py)
NO_JIT_SKIP='not reach_the_set_point and not rests_where and not exceeds_the_limit
  and not saturates_the_actuators and not trends_reported and not carries_true_pose
  and not compiled_loop_equals and not one_kernel_call and not stay_finite_and_bounded
  and not end_stops_cannot_be_passed and not falls_and_rests_on_its_stops
  and not resting_tool_gives'
NO_JIT_SKIP=$(echo $NO_JIT_SKIP)
run() {
  "$@"
  local rc=$?
  if [ "$rc" -eq 5 ]; then
    echo "run_tests: pytest collected no test - treated as a failure" >&2
    return 1
  fi
  return "$rc"
}
run python -m pytest -q -p no:cacheprovider -rs --durations=15 "$@" test
rc=$?
if [ "$#" -eq 0 ]; then
  echo "run_tests: core tests with NUMBA_DISABLE_JIT=1" >&2
  NUMBA_DISABLE_JIT=1 run python -m pytest -q -p no:cacheprovider -rs -m "not slow" \
    -k "$NO_JIT_SKIP" "${CORE_TESTS[@]}"
  rc2=$?
  [ "$rc" -ne 0 ] || rc=$rc2
fi
exit "$rc"
