#!/bin/bash
# The ft7 fine-tune (issue 28): from v4 (the default), ft6's data plus the sparse 2 Hz drives.
# RUNS (default /work/runs28) holds sim/ (make_sparse.py) and ft7/; ft6's data in runs26b/c.
W=${WORK:-/work}; RUNS=${RUNS:-$W/runs28}
cd "$(dirname "$0")/../.."
export PYTHONPATH=$PWD OMP_NUM_THREADS=1
date -u
nice -n 19 ${PY:-python} examples/train_composite.py --data-root $W/runs26b/data2 \
  --sim-root $W/runs26b/sim --barrier-root $W/runs26c/sim --sparse-root $RUNS/sim \
  --shared $W/shared/data --out $RUNS/ft7 --recipe ft7 --init default --steps ${STEPS:-1000} \
  --block-lr-scale 0.3 --ego auto
date -u
echo TRAINDONE
