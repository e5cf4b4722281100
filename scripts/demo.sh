#!/usr/bin/env bash
# make demo: the main job (sourced environment from the Makefile).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p results
exe=install/spm_control/lib/spm_control
{
  echo "== IPK of the paper's set points (eqs. 16/18 and 19/20)"
  "$exe/kinematics_cli" ipk -15 -15 -15 --deg
  "$exe/kinematics_cli" ipk 15 0 0 --deg
  echo "== DPK of the strokes of eq. (18): every branch, the feasible one marked"
  "$exe/kinematics_cli" dpk 516.4 430.6 445.6 --mm
} | tee results/kinematics_demo.txt
