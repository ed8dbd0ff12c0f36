"""Self-adaptation: the drive labels itself (pseudo-labels from the map's evidence) and the
network is fine-tuned on them (``mambamos adapt``, ``staticmap build --adapt``)."""

from staticmap.adapt.config import AdaptConfig, PseudoLabelConfig
from staticmap.adapt.pseudo_labels import PseudoLabels, pseudo_labels

__all__ = ["AdaptConfig", "PseudoLabelConfig", "PseudoLabels", "pseudo_labels"]
