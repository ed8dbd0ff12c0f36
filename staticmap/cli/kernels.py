"""``staticmap compile-kernels``: the compiled loops ahead of time, so a build never imports numba."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import typer

from staticmap.cli.app import app


@app.command("compile-kernels")
def compile_kernels(
    folder: Optional[Path] = typer.Option(
        None,
        help="Write the extensions under this folder "
        "(default: inside each package, else ~/.cache/staticmap).",
    ),
) -> None:
    """Compile staticmap's and MambaMOS's numba kernels ahead of time for this CPU.

    Runs a small simulated build with numba's JIT (every kernel with the types a build
    passes), then compiles those versions into one extension module a package (numba.pycc;
    needs a C compiler). Builds then skip numba's import and set-up, about 1-2 CPU s in each
    of their two processes. Without it everything works the same, through numba's JIT.

    Example: [bold]staticmap compile-kernels[/bold]
    """
    if "mambamos.kernels" in __import__("sys").modules:
        raise typer.BadParameter("kernels were imported before compile-kernels could set the JIT")
    os.environ["STATICMAP_KERNELS"] = "jit"  # before any kernel module is imported
    from mambamos.kernels.compile import compile_package
    from staticmap.pipeline.kernel_workload import run_workload

    run_workload()
    for package in ("mambamos", "staticmap"):
        where = compile_package(package, folder / package if folder else None)
        typer.echo(f"compiled {package}'s kernels into {where}")
