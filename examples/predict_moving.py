"""Moving points of every scan with MambaMOS from Python, with and without the visibility gate.

    python examples/predict_moving.py ../shared/data/nuscenes_0002 [--frames 10]

The command line does the same: ``mambamos predict SEQ --out DIR [--no-gate]``. The sequence is
read through the sensor-frame crop as ``mambamos predict`` reads it; poses are the sequence's,
else estimated with KISS-ICP. Where the scans have labels, the moving IoU of both is printed.
"""

import argparse
import itertools

import numpy as np

from mambamos import load_model, predict_sequence
from mambamos.frontend import sensor_cropped
from mambamos.labels import MOS_MOVING, mos_classes
from staticmap.datasets import open_sequence


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sequence")
    parser.add_argument("--frames", type=int, default=None, help="only the first N scans")
    args = parser.parse_args()

    model = load_model("default")
    sequence = sensor_cropped(open_sequence(args.sequence), "auto")
    counts = {gate: np.zeros(3) for gate in (False, True)}  # TP, FP, FN
    for gate in (False, True):
        predictions = predict_sequence(model, sequence, progress=False, gate=gate)
        for frame, probs in itertools.islice(predictions, args.frames):
            moving = np.argmax(probs, axis=1) == MOS_MOVING
            scan = sequence[frame]
            if gate:
                print(f"scan {frame}: {moving.sum()} of {len(moving)} points moving (gated)")
            if scan.labels is not None:
                classes = mos_classes(scan.labels)
                truth, static = classes == MOS_MOVING, (classes != MOS_MOVING) & (classes != 0)
                counts[gate] += [
                    (moving & truth).sum(),
                    (moving & static).sum(),
                    (~moving & truth).sum(),
                ]
    for gate, (tp, fp, fn) in counts.items():
        if tp + fp + fn:
            print(
                f"moving IoU {'with' if gate else 'without'} the gate: {100 * tp / (tp + fp + fn):.1f}"
            )


if __name__ == "__main__":
    main()
