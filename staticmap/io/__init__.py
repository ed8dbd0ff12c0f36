"""Point-cloud file formats written in numpy: PCD (``staticmap.io.pcd``) and PLY (``staticmap.io.ply``)."""
