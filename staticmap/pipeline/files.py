"""What a build writes, by what it is: the one table of output names, read by the pipeline,
the CLI, the demo and the viewer (a module of its own, so that reading it imports nothing)."""

FILES: dict[str, str] = {
    "static map": "static_map.ply",
    "raw map": "raw_map.ply",
    "poses": "poses.txt",
    "poses (TUM)": "poses_tum.txt",
    "labels": "labels",
    "report": "report.json",
    "picture": "report.png",
    "config": "config.yaml",
}


def listed(*names: str) -> str:
    """``names`` as a user reads them: "static_map.ply, raw_map.ply, labels/"."""
    return ", ".join(FILES[name] + ("/" if name == "labels" else "") for name in names)
