"""The batch's summary: ``OUT/summary.json`` (written atomically) and its table."""

from __future__ import annotations

from pathlib import Path

from mambamos.files.atomic import write_json

SUMMARY = "summary.json"
COLUMNS = (
    "drive",
    "status",
    "scans",
    "kept %",
    "ghosts before",
    "ghosts after",
    "time [s]",
    "node",
    "error",
)


def make_summary(rows: list[dict], facts: dict, wall: float) -> dict:
    """The summary dict: how it ran (``facts``), the totals, one row per drive in input order."""
    built = [row for row in rows if row.get("status") == "built"]
    scans = sum(row.get("scans") or 0 for row in built)
    return {
        **facts,
        "drives": len(rows),
        "built": len(built),
        "skipped": sum(row.get("status") == "skipped" for row in rows),
        "failed": sum(row.get("status") == "failed" for row in rows),
        "scans_built": scans,
        "wall_seconds": round(wall, 2),
        "scans_per_second": round(scans / wall, 3) if wall > 0 else None,
        "rows": rows,
    }


def write_summary(out: Path, summary: dict) -> Path:
    path = Path(out) / SUMMARY
    write_json(path, summary)
    return path


def table_cells(row: dict) -> list[str]:
    """One drive's cells, in :data:`COLUMNS`' order."""
    node = row.get("node_id")
    node = f"{row.get('node_ip', '')} {node[:8]}" if node else row.get("host", "")
    return [
        row["drive"],
        row.get("status", ""),
        _number(row.get("scans")),
        _number(row.get("kept_percent")),
        _number(row.get("ghosts_before")),
        _number(row.get("ghosts_after")),
        _number(row.get("seconds")),
        node,
        row.get("error", "") or "",
    ]


def summary_table(summary: dict):
    """A rich Table of the summary's rows and a caption with the totals."""
    from rich.table import Table

    table = Table(
        title=f"{summary['drives']} drives on {summary['backend']}",
        caption=f"{summary['built']} built, {summary['skipped']} skipped, {summary['failed']} "
        f"failed; {summary['scans_built']} scans in {summary['wall_seconds']} s "
        f"({summary['scans_per_second']} scans/s)",
    )
    for column in COLUMNS:
        table.add_column(column, overflow="fold")
    for row in summary["rows"]:
        table.add_row(*table_cells(row))
    return table


def _number(value) -> str:
    if value is None:
        return "-"
    return f"{value:,}" if isinstance(value, int) else f"{value:.1f}"
