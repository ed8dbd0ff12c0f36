"""Point-cloud file formats in numpy: PCD (``staticmap.io.pcd``), PLY (``staticmap.io.ply``)."""
