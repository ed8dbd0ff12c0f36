#!/bin/bash
# The ft8 fine-tune (issue 26): from v4 (the default), composites of the fixed composition
# (make_comp3.sh, RUNS/data3), ft6's barrier drives, the simulated drives twice, nuScenes 0001/0002.
# OUTNAME (default ft8) names the run folder; ft9 is STEPS=1600 OUTNAME=ft9.
W=${WORK:-/work}; RUNS=${RUNS:-$W/runs41}
cd "$(dirname "$0")/../.."
export PYTHONPATH=$PWD OMP_NUM_THREADS=1
date -u
nice -n 19 ${PY:-python} examples/train_composite.py --data-root $RUNS/data3 \
  --sim-root $W/runs26b/sim --barrier-root $W/runs26c/sim \
  --shared $W/shared/data --out $RUNS/${OUTNAME:-ft8} --recipe ft8 --init default --steps ${STEPS:-800} \
  --block-lr-scale 0.3 --ego auto
date -u
echo TRAINDONE
