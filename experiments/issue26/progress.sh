#!/bin/bash
# A progress check of a running fine-tune on a subset (every 3rd window of the held-out nuScenes
# scene and of the evaluation composite, the raw KITTI-360 frames every 3rd), on a snapshot of
# RUN/last.pt. Usage: [RUNS=DIR] [STATICMAP_SHARED_DATA=DIR] [PYTHON=python] progress.sh RUN [WEIGHTS...]
# (RUNS/data/k360_eval901 from make_comp.sh, RUNS/k360_poses/poses.txt from `staticmap poses`).
RUN=$1; shift
REPO=$(cd "$(dirname "$0")/../.." && pwd)
cd "$REPO"; export PYTHONPATH=$REPO OMP_NUM_THREADS=1
RUNS=${RUNS:-$REPO/../runs26}
SHARED=${STATICMAP_SHARED_DATA:-$REPO/../shared/data}
PY=${PYTHON:-python}
step=$($PY -c "import torch,sys; print(torch.load(sys.argv[1], map_location='cpu', weights_only=True)['step'])" $RUN/last.pt)
cp $RUN/last.pt $RUN/step$step.pt
nice -n 19 $PY benchmarks/composite_mos_check.py --weights "$@" $RUN/step$step.pt --stride 3 \
  --nuscenes $SHARED/nuscenes_0004 --composite $RUNS/data/k360_eval901 \
  --kitti360 $SHARED/kitti360_drive --kitti360-poses $RUNS/k360_poses/poses.txt \
  --json $RUN/progress_step$step.json 2>&1 | grep -v "^WARNING"
