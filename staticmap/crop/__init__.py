"""The sensor-frame crop: too-near returns and the ego vehicle's own, dropped before any stage.

``view.CroppedView`` hands out a sequence's scans cropped (``view.CropConfig``: ``min_range``, the
roof box, ``ego``); ``ego.cropped_view`` finds the car's own cells first (``ego: auto``). The
build reads every sequence through it; so do the network's front ends (``mambamos predict``,
training with ``TrainSettings.crop``), which is why it sits on the stages floor, below both.
"""
