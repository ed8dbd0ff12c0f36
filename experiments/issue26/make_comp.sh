#!/bin/bash
# Composited training data (object kinds bus and trailer held out for the evaluation composites).
cd /work/wt26
export PYTHONPATH=/work/wt26 OMP_NUM_THREADS=1
SM="/work/main/.venv/bin/python -c 'from staticmap.cli import main; main()'"
D=/work/runs26/data
K=/work/shared/data/kitti360_drive
TRAIN_KINDS=car,van,person,cyclist,fence,generic
run() { eval nice -n 10 $SM simulate "$@" --overwrite; }
for seed in 1 2 3 4 5 6; do
  run $D/k360_c$seed --background $K --background-poses /work/runs26/k360_poses/poses.txt --seed $seed --movers $((16 + seed)) --standing 8 --kinds $TRAIN_KINDS --ignore-beyond 50
done
for scene in 0001 0002; do for seed in 1 2 3; do
  run $D/nus${scene}_c$seed --background /work/shared/data/nuscenes_$scene --seed $seed --movers 20 --standing 8 --kinds $TRAIN_KINDS
done; done
# Evaluation: an unseen seed, every kind (bus and trailer never trained).
run $D/k360_eval901 --background $K --background-poses /work/runs26/k360_poses/poses.txt --seed 901 --movers 18 --standing 8 --ignore-beyond 50
echo done
