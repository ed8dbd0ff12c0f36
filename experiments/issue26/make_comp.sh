#!/bin/bash
# Composited training data (object kinds bus and trailer held out for the evaluation composites).
# Usage: [RUNS=DIR] [STATICMAP_SHARED_DATA=DIR] [PYTHON=python] bash experiments/issue26/make_comp.sh
# (defaults: ../runs26 and ../shared/data beside the repository; RUNS/k360_poses/poses.txt from
# `staticmap poses` of the KITTI-360 drive).
REPO=$(cd "$(dirname "$0")/../.." && pwd)
cd "$REPO"
export PYTHONPATH=$REPO OMP_NUM_THREADS=1
RUNS=${RUNS:-$REPO/../runs26}
SHARED=${STATICMAP_SHARED_DATA:-$REPO/../shared/data}
SM="${PYTHON:-python} -c 'from staticmap.cli import main; main()'"
D=$RUNS/data
K=$SHARED/kitti360_drive
TRAIN_KINDS=car,van,person,cyclist,fence,generic
run() { eval nice -n 10 $SM simulate "$@" --overwrite; }
for seed in 1 2 3 4 5 6; do
  run $D/k360_c$seed --background $K --background-poses $RUNS/k360_poses/poses.txt --seed $seed --movers $((16 + seed)) --standing 8 --kinds $TRAIN_KINDS --ignore-beyond 50
done
for scene in 0001 0002; do for seed in 1 2 3; do
  run $D/nus${scene}_c$seed --background $SHARED/nuscenes_$scene --seed $seed --movers 20 --standing 8 --kinds $TRAIN_KINDS
done; done
# Evaluation: an unseen seed, every kind (bus and trailer never trained).
run $D/k360_eval901 --background $K --background-poses $RUNS/k360_poses/poses.txt --seed 901 --movers 18 --standing 8 --ignore-beyond 50
echo done
