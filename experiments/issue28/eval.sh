#!/bin/bash
# usage: eval.sh WEIGHTS TAG  (network alone; issue 26's table, as /work/runs26c/eval.sh, at nice 19,
# from this checkout, json into $RUNS; then compare_removal's sparse drives, from make_sparse.py --benchmark)
W=$1; T=$2
cd "$(dirname "$0")/../.."
R=/work/runs26b; C=/work/runs26c; S=/work/shared/data; RUNS=${RUNS:-/work/runs28}
export OMP_NUM_THREADS=${THREADS:-2} PYTHONPATH=$PWD
PY="nice -n 19 ${PYBIN:-python}"
date -u
$PY benchmarks/composite_mos_check.py --weights $W --nuscenes $S/nuscenes_0004 $S/nuscenes_0001 $S/nuscenes_0002 --composite $R/data/k360_eval901 --kitti360 $S/kitti360_drive --kitti360-poses $R/k360_poses/poses.txt --sim $C/sim/bar_eval_690 $C/sim/bar_eval_691 $C/sim/bar_eval_692 --threads ${THREADS:-2} --json $RUNS/${T}_real.json 2>&1 | grep -v "^WARNING"
date -u
$PY benchmarks/composite_mos_check.py --weights $W --kitti360 $S/kitti360_drive --kitti360-poses $R/k360_poses/poses.txt --disocclusion --sim $R/sim/eval_900 $R/sim/eval_901 --stride 2 --threads ${THREADS:-2} --json $RUNS/${T}_sim.json 2>&1 | grep -v "^WARNING"
date -u
echo EVALDONE
