#!/bin/bash
# The pre-issue-28 build (649cc89, v4) on the same hilly drives, scored by drive labels and motion labels.
cd /work/pre28/benchmarks
for labels in drive motion; do
  for seq in vlp16-hilly-10hz vlp16-hilly-2hz hdl32-hilly-10hz hdl32-hilly-2hz; do
    PYTHONPATH=/work/pre28:/work/pre28/benchmarks nice -n 5 /work/main/.venv/bin/python -c "
import json, sys
from compare_removal import evaluate
row = evaluate('staticmap-both', '/work/s41/cr28_$labels/$seq')
row.update(sequence='$seq', labels='$labels', tree='649cc89')
print(json.dumps(row), flush=True)
" >> /work/s42/pre28_rows.jsonl
    echo "$labels $seq done $(date +%T)"
  done
done
