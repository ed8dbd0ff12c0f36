"""MambaMOS speed and memory on this machine.

1. Selective scan: the chunked scan against the sequential reference and a naive full-state scan
   (all (B, D, L, N) states materialised), time and peak memory, L = 1e4 .. 1e6.
2. Model presets: forward time and peak memory on an 8-scan window of a simulated 64-beam
   sequence, for ``cpu`` and ``paper``.

Each case runs in a fresh subprocess; peak memory is the growth of the peak resident set size
over the size just before the timed call. Run from the repository root:

    python benchmarks/bench_mambamos.py [--threads 1] [--lengths 10000 100000 1000000] [--skip-paper]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

from _common import resident_mb

from staticmap.pipeline.report import peak_memory_mb


def naive_full_state_scan(u, delta, A, B, C):
    """Materialise exp(delta A) and delta B u for all L, then keep every state (B, D, L, N)."""
    import torch

    dA = torch.exp(delta.unsqueeze(-1) * A[:, None, :])
    dBu = (delta * u).unsqueeze(-1) * B.transpose(1, 2).unsqueeze(1)
    states = torch.empty_like(dBu)
    x = torch.zeros_like(dBu[:, :, 0])
    for t in range(u.shape[-1]):
        x = dA[:, :, t] * x + dBu[:, :, t]
        states[:, :, t] = x
    return (states * C.transpose(1, 2).unsqueeze(1)).sum(-1)


def run_scan_case(kind: str, length: int, dim: int, state: int) -> dict:
    import torch

    from mambamos.ops.selective_scan import selective_scan_chunked, selective_scan_sequential

    gen = torch.Generator().manual_seed(0)
    u = torch.randn(1, dim, length, generator=gen)
    delta = torch.rand(1, dim, length, generator=gen) * 0.1
    A = -torch.exp(torch.randn(dim, state, generator=gen))
    B = torch.randn(1, state, length, generator=gen)
    C = torch.randn(1, state, length, generator=gen)

    def backward(scan):
        inputs = [t.requires_grad_() for t in (u, delta, B, C)]
        scan(*inputs[:2], A, *inputs[2:]).sum().backward()

    functions = {
        "chunked": lambda: selective_scan_chunked(u, delta, A, B, C),
        "sequential": lambda: selective_scan_sequential(u, delta, A, B, C),
        "naive-full-state": lambda: naive_full_state_scan(u, delta, A, B, C),
        "chunked fwd+bwd": lambda: backward(selective_scan_chunked),
        "sequential fwd+bwd": lambda: backward(selective_scan_sequential),
    }
    before = resident_mb()
    start, cpu = time.perf_counter(), time.process_time()
    with torch.set_grad_enabled(kind.endswith("bwd")):
        functions[kind]()
    return {
        "seconds": time.perf_counter() - start,
        "cpu_seconds": time.process_time() - cpu,
        "peak_mib": peak_memory_mb() - before,
    }


def simulated_window(beams: int, columns: int, scans: int = 8):
    from mambamos.data import scans_to_current_frame
    from staticmap.simulation import SensorConfig, SimulationConfig, simulate

    sequence = simulate(
        SimulationConfig(
            frames=scans + 12, seed=0, sensor=SensorConfig(beams=beams, columns=columns)
        )
    )
    window = [sequence[i] for i in range(scans + 11, 11, -1)]  # current scan first, while driving
    return scans_to_current_frame(window), [s.intensity for s in window]


def run_model_case(preset_name: str, beams: int, columns: int) -> dict:
    import torch

    from mambamos.data import window_to_point
    from mambamos.model import MambaMOS
    from mambamos.presets import preset

    clouds, intensity = simulated_window(beams, columns)
    training = preset_name.endswith("+train")
    config = preset(preset_name.removesuffix("+train"))
    torch.manual_seed(0)
    model = MambaMOS(config).train(training)
    point, _ = window_to_point(clouds, intensity, grid_size=config.grid_size)
    before = resident_mb()
    times, cpus = [], []
    with torch.set_grad_enabled(training):
        for _ in range(2 if config.enc_channels[-1] >= 512 else 3):
            start, cpu = time.perf_counter(), time.process_time()
            logits = model(point)
            if training:  # one training step's forward and backward
                logits.logsumexp(dim=1).mean().backward()
            times.append(time.perf_counter() - start)
            cpus.append(time.process_time() - cpu)
    return {
        "raw_points": int(sum(len(c) for c in clouds)),
        "voxels": len(point),
        "grid": config.grid_size,
        "parameters": sum(p.numel() for p in model.parameters()),
        "seconds": min(times),
        "cpu_seconds": min(cpus),
        "peak_mib": peak_memory_mb() - before,
    }


def child(args: argparse.Namespace) -> None:
    import torch

    torch.set_num_threads(args.threads)
    if args.case == "scan":
        result = run_scan_case(args.kind, args.length, args.dim, args.state)
    else:
        result = run_model_case(args.kind, args.beams, args.columns)
    print("RESULT " + json.dumps(result))


def spawn(extra: list[str], threads: int, timeout: float) -> dict | None:
    command = [sys.executable, __file__, "--child", "--threads", str(threads), *extra]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None
    for line in done.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    sys.stderr.write(done.stderr)
    return None


def machine() -> str:
    import torch

    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as handle:
            model = next(
                line.split(":", 1)[1].strip() for line in handle if line.startswith("model name")
            )
    except (OSError, StopIteration):
        pass
    return (
        f"{model}, {os.cpu_count()} logical CPUs, load average {os.getloadavg()[0]:.1f}; "
        f"Python {platform.python_version()}, torch {torch.__version__}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads (1: on a shared machine more threads were much slower)",
    )
    parser.add_argument("--lengths", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    parser.add_argument(
        "--dim", type=int, default=64, help="scan channels D (64 = stage 0 of paper)"
    )
    parser.add_argument("--state", type=int, default=16, help="scan state size N")
    parser.add_argument(
        "--reference-max",
        type=int,
        default=100_000,
        help="longest L for the sequential and naive scans (they are slow)",
    )
    parser.add_argument(
        "--grad-max", type=int, default=100_000, help="longest L for the forward+backward rows"
    )
    parser.add_argument("--beams", type=int, default=64)
    parser.add_argument("--columns", type=int, default=1024)
    parser.add_argument("--skip-paper", action="store_true")
    parser.add_argument("--timeout", type=float, default=900)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--case", default="scan", help=argparse.SUPPRESS)
    parser.add_argument("--kind", default="chunked", help=argparse.SUPPRESS)
    parser.add_argument("--length", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args)
        return

    print(f"machine: {machine()}; torch threads {args.threads}")
    print("command: python " + " ".join(sys.argv))
    print()
    print(
        f"Selective scan, B=1, D={args.dim}, N={args.state}, float32 (forward without grad unless fwd+bwd)"
    )
    print("| L | implementation | wall s | CPU s | peak MiB |")
    print("|---|---|---|---|---|")
    for length in args.lengths:
        for kind in (
            "chunked",
            "sequential",
            "naive-full-state",
            "chunked fwd+bwd",
            "sequential fwd+bwd",
        ):
            if kind.endswith("bwd") and length > (
                args.grad_max if kind.startswith("chunked") else args.reference_max // 10
            ):
                continue
            if kind in ("sequential", "naive-full-state") and length > args.reference_max:
                need = 3 * args.dim * args.state * length * 4 / 2**20
                note = f"~{need:,.0f} (est.)" if kind == "naive-full-state" else "-"
                print(f"| {length:,} | {kind} | not run | - | {note} |")
                continue
            extra = [
                "--case",
                "scan",
                "--kind",
                kind,
                "--length",
                str(length),
                "--dim",
                str(args.dim),
                "--state",
                str(args.state),
            ]
            result = spawn(extra, args.threads, args.timeout)
            if result is None:
                print(f"| {length:,} | {kind} | failed or timed out | - | - |")
            else:
                print(
                    f"| {length:,} | {kind} | {result['seconds']:.2f} | {result['cpu_seconds']:.2f} | {result['peak_mib']:.0f} |"
                )
        sys.stdout.flush()
    print()
    print(
        f"Model on an 8-scan window, simulated {args.beams}-beam x {args.columns} columns "
        "(forward in eval mode without grad; +train: forward and backward in train mode)"
    )
    print("| preset | parameters | raw points | grid m | voxels | wall s | CPU s | peak MiB |")
    print("|---|---|---|---|---|---|---|---|")
    for name in ("cpu", "cpu+train") if args.skip_paper else ("cpu", "cpu+train", "paper"):
        extra = [
            "--case",
            "model",
            "--kind",
            name,
            "--beams",
            str(args.beams),
            "--columns",
            str(args.columns),
        ]
        r = spawn(extra, args.threads, args.timeout)
        if r is None:
            print(f"| {name} | failed or timed out | | | | | | |")
        else:
            print(
                f"| {name} | {r['parameters']:,} | {r['raw_points']:,} | {r['grid']} | {r['voxels']:,} | "
                f"{r['seconds']:.2f} | {r['cpu_seconds']:.2f} | {r['peak_mib']:.0f} |"
            )
        sys.stdout.flush()


if __name__ == "__main__":
    main()
