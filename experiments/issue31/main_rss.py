"""The mapper's own RSS once made and its network process ready (MambaMOS in its process):
the main process no longer loads the weights (``pipeline.online_labeler``)."""

import os
import sys

import staticmap
from staticmap.pipeline.online_config import OnlineConfig


def rss_mb() -> float:
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


if __name__ == "__main__":
    before = rss_mb()
    with staticmap.OnlineMapper(OnlineConfig()) as mapper:
        mapper.ready()
        print(f"RSS {before:.0f} -> {rss_mb():.0f} MB, torch imported: {'torch' in sys.modules}, "
              f"labeler {type(mapper.labeler).__name__} window {mapper.causal.window} "
              f"stride {mapper.causal.stride}")
