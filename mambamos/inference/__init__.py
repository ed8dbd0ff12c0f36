"""Inference: ``predict`` (windows of a sequence through the network, .label files out) and
``evaluate`` (moving IoU of weights on labelled sequences)."""
