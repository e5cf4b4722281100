#!/usr/bin/env bash
# make demo: the main job - case study A (eq. 16) with C1, C2 and C3 through the real ROS graph
# (lockstep, deterministic), then bags, figures, the metrics table and an animation of the
# robot per controller (results/animations/C1.gif ...) under results/.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p results
exe=install/spm_control/lib/spm_control
"$exe/kinematics_cli" ipk -15 -15 -15 --deg > results/kinematics_demo.txt
"$exe/kinematics_cli" dpk 516.4 430.6 445.6 --mm >> results/kinematics_demo.txt
python -m spm_control.tools.plant_figures --out results/plant
echo "case study A: set point (-15, -15, -15) deg applied at t = 0.5 s, 3 s of sim time"
"$exe/case_study" --case A --controller all --duration 3.0 --out results --mode lockstep
echo "animations of the robot (GIF per controller): results/animations/"
"$exe/plot" results/caseA_C1/bag results/caseA_C2/bag results/caseA_C3/bag --labels C1 C2 C3 \
  --animate --out results/animations > /dev/null
echo "case study C: the tool presses on the plane (20 N), C3 and C4, at 1e3, 1e4, 1e5 N/m"
for k in 1e3 1e4 1e5; do
  "$exe/case_study" --case C --controller all --env-stiffness "$k" --out "results/caseC_k$k" \
    --mode lockstep
done
echo "results: $(ls -d results/caseA_* results/caseC_k* results/animations/*.gif | tr '\n' ' ')"
