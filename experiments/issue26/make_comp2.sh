#!/bin/bash
# The second training set (run ft4): composites made with this checkout's composition (objects near
# the sensor stand on ground the background saw), more seeds than ft3's (12 KITTI-360, 4 per
# nuScenes scene), kinds bus and trailer held out.
# Usage: [RUNS=DIR] [STATICMAP_SHARED_DATA=DIR] [PYTHON=python] bash experiments/issue26/make_comp2.sh
# (defaults: ../runs26 and ../shared/data beside the repository; the composites go to RUNS/data2,
# RUNS/k360_poses/poses.txt from `staticmap poses` of the KITTI-360 drive).
REPO=$(cd "$(dirname "$0")/../.." && pwd)
cd "$REPO"
export PYTHONPATH=$REPO OMP_NUM_THREADS=1
RUNS=${RUNS:-$REPO/../runs26}
SHARED=${STATICMAP_SHARED_DATA:-$REPO/../shared/data}
SM="${PYTHON:-python} -c 'from staticmap.cli import main; main()'"
D=$RUNS/data2
K=$SHARED/kitti360_drive
POSES=$RUNS/k360_poses/poses.txt
TRAIN_KINDS=car,van,person,cyclist,fence,generic
run() { eval nice -n 19 $SM simulate "$@" --overwrite; }
for seed in $(seq 11 22); do
  run $D/k360_c$seed --background $K --background-poses $POSES --seed $seed \
    --movers $((12 + seed % 12)) --standing 8 --kinds $TRAIN_KINDS --ignore-beyond 50
done
# The composition above places few moving cars and vans on this narrow street (a moving object must
# be clear of real structure at every scan time): seeds 11-22 hold none; seeds 31-40 place 1-4 each.
# These add them.
for seed in $(seq 31 40); do
  run $D/k360_cars$seed --background $K --background-poses $POSES --seed $seed \
    --movers 10 --standing 2 --kinds car,van --ignore-beyond 50
done
for scene in 0001 0002; do for seed in 11 12 13 14; do
  run $D/nus${scene}_c$seed --background $SHARED/nuscenes_$scene --seed $seed --movers 20 --standing 8 \
    --kinds $TRAIN_KINDS
done; done
echo done
