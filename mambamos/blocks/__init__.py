"""The network's blocks: ``tcbe`` (time-clue bootstrapping embedding), ``mssm`` (the
motion-aware state-space model) and ``block`` (one U-Net block: SubMConv + MSSM + MLP)."""
