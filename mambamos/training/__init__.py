"""Training: ``train`` (the loop and its settings), ``dataset`` (labelled windows from sequences),
``window``/``window_augment``/``window_motion`` (the no-shortcut window transforms), ``augment``
(the official whole-cloud augmentations), ``losses`` and ``distributed`` (DDP helpers)."""
