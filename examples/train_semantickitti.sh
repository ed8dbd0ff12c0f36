#!/usr/bin/env bash
# Train the `paper` preset (official MambaMOS sizes, 0.09 m voxels, 8 scans) on the real
# SemanticKITTI layout, then evaluate on the validation sequence 08 by the official protocol.
#
#   KITTI=/data/semantic_kitti/dataset/sequences bash examples/train_semantickitti.sh          # 1 GPU
#   KITTI=... GPUS=4 bash examples/train_semantickitti.sh                                      # torchrun
#
# Official training: sequences 00-07, 09-10, 50 epochs, AdamW (lr 8e-5 x global batch, blocks at
# 0.1x, weight decay 0.005), OneCycle, CE + Lovasz, 1 window per GPU (4 GPUs in the released run).
# Automatic mixed precision is on for CUDA. A stopped run resumes from $OUT/last.pt.
set -euo pipefail

KITTI=${KITTI:?set KITTI to the folder that holds the sequences 00 ... 21}
OUT=${OUT:-runs/semantickitti_paper}
EPOCHS=${EPOCHS:-50}
GPUS=${GPUS:-1}

DATA=()
for seq in 00 01 02 03 04 05 06 07 09 10; do
  DATA+=(--data "$KITTI/$seq")
done

if [ "$GPUS" -gt 1 ]; then
  # One process per GPU; DistributedDataParallel, NCCL. On several machines use
  # --nnodes N --node_rank R --rdzv_endpoint HOST:PORT instead of --standalone.
  torchrun --standalone --nproc_per_node "$GPUS" -m mambamos.cli train \
    --preset paper --epochs "$EPOCHS" --out "$OUT" "${DATA[@]}"
else
  mambamos train --preset paper --epochs "$EPOCHS" --out "$OUT" "${DATA[@]}"
fi

mambamos eval --weights "$OUT/last.pt" --data "$KITTI/08"
