"""Moving IoU by the official protocol (``mambamos.inference.evaluate.MOSEvaluator``) on every k-th frame:
a cheaper ``mambamos eval`` for a shared CPU (docs/model_card.md uses k = 2)::

    python benchmarks/mos_eval_strided.py --weights default --stride 2 data/sim/eval_900 data/sim/eval_901
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("sequences", nargs="+")
    parser.add_argument("--weights", default="default")
    parser.add_argument("--stride", type=int, default=2)
    parser.add_argument("--json", action="store_true", help="also print the scores as JSON")
    args = parser.parse_args()
    import torch

    from mambamos.checkpoint import load_model
    from mambamos.data import read_window
    from mambamos.inference.evaluate import MOSEvaluator, format_result
    from mambamos.inference.predict import predict_window
    from staticmap.datasets import open_sequence

    torch.set_num_threads(1)
    model = load_model(args.weights)
    results = {}
    for path in args.sequences:
        sequence = open_sequence(path)
        evaluator = MOSEvaluator()
        for frame in range(0, len(sequence), args.stride):
            scans = read_window(sequence, frame, model.config.num_scans)
            if scans[0].labels is None:
                continue
            probabilities = predict_window(model, scans)[0]
            evaluator.add_labels(np.argmax(probabilities, axis=1), scans[0].labels, scans[0].points)
        results[path] = evaluator.result()
        print(
            format_result(
                results[path], title=f"{path} (weights {args.weights}, every {args.stride}th frame)"
            ),
            flush=True,
        )
    if args.json:
        print(json.dumps(results, default=float))


if __name__ == "__main__":
    main()
