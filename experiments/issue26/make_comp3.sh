#!/bin/bash
# The third training set (run ft8): composites of the fixed composition (each object drawn once,
# only its placement retried: fast cars, vans beside the ego), 16 KITTI-360 seeds and 3 per
# nuScenes training scene; kinds bus and trailer held out as before (the evaluation composite,
# seed 902, has them).
# Usage: [RUNS=DIR] [STATICMAP_SHARED_DATA=DIR] [PYTHON=python] bash experiments/issue26/make_comp3.sh
# (the composites go to RUNS/data3; RUNS/k360_poses/poses.txt from `staticmap poses` of the drive).
REPO=$(cd "$(dirname "$0")/../.." && pwd)
cd "$REPO"
export PYTHONPATH=$REPO OMP_NUM_THREADS=1
RUNS=${RUNS:-$REPO/../runs26}
SHARED=${STATICMAP_SHARED_DATA:-$REPO/../shared/data}
SM="${PYTHON:-python} -c 'from staticmap.cli import main; main()'"
D=$RUNS/data3
K=$SHARED/kitti360_drive
POSES=${POSES:-$RUNS/k360_poses/poses.txt}
TRAIN_KINDS=car,van,person,cyclist,fence,generic
run() { eval nice -n 19 $SM simulate "$@" --overwrite; }
for seed in $(seq 41 56); do
  run $D/k360_f$seed --background $K --background-poses $POSES --seed $seed \
    --movers $((14 + seed % 9)) --standing 8 --kinds $TRAIN_KINDS --ignore-beyond 50
done
for scene in 0001 0002; do for seed in 41 42 43; do
  run $D/nus${scene}_f$seed --background $SHARED/nuscenes_$scene --seed $seed --movers 20 \
    --standing 8 --kinds $TRAIN_KINDS
done; done
echo done
