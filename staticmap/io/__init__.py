"""File formats in numpy, the one home of readers and writers: KITTI / SemanticKITTI
(``staticmap.io.kitti``), TUM trajectories (``staticmap.io.tum``), PCD (``staticmap.io.pcd``)
and PLY (``staticmap.io.ply``)."""
