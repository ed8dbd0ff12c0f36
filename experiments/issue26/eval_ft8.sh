#!/bin/bash
# usage: eval_ft8.sh WEIGHTS TAG: issue 26's table (network alone, every window) as
# experiments/issue28/eval.sh, with the composite of the fixed composition (seed 902, COMPOSITE)
# in place of k360_eval901 (made by `staticmap simulate COMPOSITE --background
# ../shared/data/kitti360_drive --background-poses POSES --seed 902 --movers 18 --standing 8
# --ignore-beyond 50`); json into $RUNS.
W=$1; T=$2
cd "$(dirname "$0")/../.."
R=/work/runs26b; C=/work/runs26c; S=/work/shared/data; RUNS=${RUNS:-/work/runs41}
COMPOSITE=${COMPOSITE:-/work/s40/k360_eval902}
export OMP_NUM_THREADS=${THREADS:-2} PYTHONPATH=$PWD
PY="nice -n ${NICE:-0} ${PYBIN:-python}"
date -u
$PY benchmarks/composite_mos_check.py --weights $W --nuscenes $S/nuscenes_0004 $S/nuscenes_0001 $S/nuscenes_0002 --composite $COMPOSITE --kitti360 $S/kitti360_drive --kitti360-poses $R/k360_poses/poses.txt --sim $C/sim/bar_eval_690 $C/sim/bar_eval_691 $C/sim/bar_eval_692 --threads ${THREADS:-2} --json $RUNS/${T}_real.json 2>&1 | grep -v "^WARNING"
date -u
$PY benchmarks/composite_mos_check.py --weights $W --kitti360 $S/kitti360_drive --kitti360-poses $R/k360_poses/poses.txt --disocclusion --sim $R/sim/eval_900 $R/sim/eval_901 --stride 2 --threads ${THREADS:-2} --json $RUNS/${T}_sim.json 2>&1 | grep -v "^WARNING"
date -u
echo EVALDONE
