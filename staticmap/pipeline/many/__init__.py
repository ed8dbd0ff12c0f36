"""Many drives at once (``staticmap build-many``): one build per drive, as Ray tasks on a
cluster, on a local Ray instance, or in a plain process pool when Ray is not installed.

``build_many(drives, out)`` (:mod:`.batch`) plans the drives (:mod:`.drives`), runs one
:func:`~staticmap.pipeline.many.task.run_drive` per drive (:mod:`.cluster` on Ray,
:mod:`.processes` without it) and writes ``out/summary.json`` (:mod:`.summary`).
"""
