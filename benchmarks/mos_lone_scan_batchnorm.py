"""Why a lone scan is flagged: moving share of a scan alone and in its full window, with the
BatchNorm layers using their running statistics (inference) or the window's own statistics (what
training with one window per step sees). Issue 10; see docs/model_card.md::

    python benchmarks/mos_lone_scan_batchnorm.py --weights default --sequence data/sim/eval_900
"""

from __future__ import annotations

import argparse
import platform

import numpy as np


def moving_share(model, scans, window_statistics: bool) -> float:
    import torch

    from mambamos.inference.predict import predict_window
    from mambamos.labels import MOS_MOVING

    norms = [m for m in model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    momenta = [m.momentum for m in norms]
    keep_eval = model.eval
    if window_statistics:  # predict_window calls model.eval(); keep the norms on batch statistics
        model.eval = lambda: model
        for norm in norms:
            norm.train()
            norm.momentum = 0.0  # the running statistics stay as they are
    try:
        probabilities = predict_window(model, scans)[0]
    finally:
        model.eval = keep_eval
        for norm, momentum in zip(norms, momenta):
            norm.eval()
            norm.momentum = momentum
    return float(np.mean(np.argmax(probabilities, axis=1) == MOS_MOVING))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--weights", nargs="+", default=["default"])
    parser.add_argument("--sequence", default="data/sim/eval_900")
    parser.add_argument("--frames", type=int, nargs="+", default=[20, 50, 80])
    args = parser.parse_args()
    import torch

    from mambamos.checkpoint import load_model
    from mambamos.training.dataset import read_window
    from staticmap.datasets import open_sequence

    torch.set_num_threads(1)
    sequence = open_sequence(args.sequence)
    print(
        f"# {args.sequence}, frames {args.frames}; {platform.processor() or platform.machine()}, 1 thread"
    )
    print(
        "| weights | frame | lone, running stats % | lone, window stats % | window, running % | window, window stats % |"
    )
    print("|---|---|---|---|---|---|")
    for weights in args.weights:
        model = load_model(weights)
        for frame in args.frames:
            scans = read_window(sequence, frame, model.config.num_scans)
            cells = [
                100 * moving_share(model, window, stats)
                for window in (scans[:1], scans)
                for stats in (False, True)
            ]
            print(
                f"| {weights} | {frame} | " + " | ".join(f"{c:.2f}" for c in cells) + " |",
                flush=True,
            )


if __name__ == "__main__":
    main()
