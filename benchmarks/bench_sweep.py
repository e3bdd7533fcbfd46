"""(c) Strategy sweeps: 2^16 end to end against Storm, and 2^20 / 2^24 in every format.

1. 2^16 variants (16 factors, 40 actions, 8 sub-plans), ``evaluate -f csv``
   end to end -- in one process (load, checks, sweep, CSV) and as the real
   command (a fresh interpreter each time) -- against Storm on the same 65,536
   chains (stormpy's sparse builder and R{"products"}=? [LRA], in one process; the
   median of three Storm runs, as its time moves by half between runs here).
2. The CSV writer alone on one 2^16 chunk: Arrow against Python ``repr``.
3. 2^20 and 2^24 variants (20 and 24 factors, 80 actions): wall time and peak
   memory (max RSS of the command) for text, JSON, CSV and Parquet.
4. Time per variant from 2^16 to 2^24: linear.

Medians of repeated runs; the machine is shared, so read the ratios.  The
commands run as an installed package does: with bytecode written once and
read after (``PYTHONDONTWRITEBYTECODE`` is dropped, one untimed run first).  The
side-by-side with Storm is in CPU seconds (the command's user + system time,
Storm's process time), which a loaded machine disturbs least; wall seconds
are printed beside.  ``python bench_sweep.py storm`` runs only part 1.
"""

from __future__ import annotations

import io
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import median_cpu, median_seconds, write_chain_spec
from _storm import StormChainSolver, storm_available

from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from collabassess.report.streamed import SweepRequest, stream_sweep
from collabassess.report.tabular import csv_rows, layout_of

COMMAND = [sys.executable, "-m", "collabassess", "evaluate"]
#: Storm's runs on the same chains (one takes 13-21 s here and moves by half between runs).
STORM_RUNS = 3


def in_process_csv(path: Path) -> bytes:
    out = io.BytesIO()
    stream_sweep(out, "csv", SweepRequest(load_spec(path)))
    return out.getvalue()


_MEASURE = """
import os, sys, time
start = time.perf_counter()
pid = os.fork()
if pid == 0:
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.execv(sys.executable, [sys.executable, "-m", "collabassess", "evaluate", *sys.argv[1:]])
_, status, usage = os.wait4(pid, 0)
print(status, time.perf_counter() - start, usage.ru_maxrss, usage.ru_utime + usage.ru_stime)
"""


#: As an installed package runs: bytecode may be written (a first run writes it, the timed
#: runs read it), rather than every module compiled from source in every run.
_INSTALLED_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def run_command_cpu(args: list[str]) -> tuple[float, float, float]:
    """Wall seconds, peak memory (MB, max RSS) and CPU seconds of ``collabassess evaluate ARGS``.

    A small helper interpreter forks the command: forked from this (large)
    process, the child would count its parent's pages in its own peak.
    """
    out = subprocess.run(
        [sys.executable, "-c", _MEASURE, *args],
        capture_output=True,
        text=True,
        check=True,
        env=_INSTALLED_ENV,
    ).stdout.split()
    status, elapsed, peak_kb, cpu = int(out[0]), float(out[1]), int(out[2]), float(out[3])
    if status != 0:
        raise RuntimeError(f"evaluate {args} failed with status {status}")
    return elapsed, peak_kb / 1024, cpu


def run_command(args: list[str]) -> tuple[float, float]:
    """Wall seconds and peak memory (MB, max RSS) of ``collabassess evaluate ARGS``."""
    elapsed, peak, _ = run_command_cpu(args)
    return elapsed, peak


def storm_side_by_side(path: Path, ours_in_process: float, ours_command: float) -> None:
    """Storm on the same chains, three times (its time moves by half between runs), CPU seconds."""
    if not storm_available():
        print("  stormpy not installed (pip install -e '.[bench]'): no Storm side-by-side")
        return
    plan = evaluate_spec(load_spec(path)).plans[0]
    (group,) = plan.groups
    solver = StormChainSolver()

    def storm_aprs() -> np.ndarray:
        return np.array(
            [
                solver.apr(
                    group.tau[i].tolist(),
                    group.r[i].tolist(),
                    float(group.setup_time[i]),
                    float(group.troubleshooting_time[i]),
                )
                for i in range(len(group.rows))
            ]
        )

    times = []
    for _ in range(STORM_RUNS):
        start = time.process_time()
        storm = storm_aprs()
        times.append(time.process_time() - start)
    storm_time = float(np.median(times))
    error = np.max(np.abs(storm - group.apr) / group.apr)
    print(
        f"  Storm (sparse builder + LRA), same 65,536 chains: {storm_time:.2f} s CPU "
        f"(median of {STORM_RUNS}: {', '.join(f'{t:.2f}' for t in times)})"
    )
    print(
        f"  Storm / collabassess: {storm_time / ours_in_process:.1f}x in process, "
        f"{storm_time / ours_command:.1f}x as a command (target >= 10x)"
    )
    print(f"  largest relative difference of APR: {error:.2e}")


def storm_part(folder: Path) -> Path:
    """Part 1: 2^16 variants in process and as a command (CPU medians of 5), then Storm."""
    spec16 = write_chain_spec(folder / "sweep16.yaml", 40, 5, factors=16)
    rows = in_process_csv(spec16).count(b"\n") - 1
    ours = median_cpu(lambda: in_process_csv(spec16), 5)
    target = folder / "s16.csv"
    args = [str(spec16), "-f", "csv", "-q", "-o", str(target), "--force"]
    run_command_cpu(args)  # writes the bytecode, as installing the package does
    runs = [run_command_cpu(args) for _ in range(5)]
    command = float(np.median([r[2] for r in runs]))
    wall = float(np.median([r[0] for r in runs]))
    start_up = float(np.median([run_command_cpu(["--help"])[2] for _ in range(5)]))
    print(f"16 factors, {rows:,} variants, 40 actions (8 sub-plans), -f csv:")
    print(
        f"  collabassess in process: {ours:.3f} s CPU; as a command: {command:.3f} s CPU "
        f"({wall:.3f} s wall; `evaluate --help` alone {start_up:.3f} s CPU) (medians of 5)"
    )
    storm_side_by_side(spec16, ours, command)
    return spec16


def writer_alone(path: Path) -> None:
    plan = evaluate_spec(load_spec(path)).plans[0]
    layout = layout_of([plan.factors], True, "thesis", False)
    python = median_seconds(lambda: csv_rows(plan, layout, arrow=False), 5)
    arrow = median_seconds(lambda: csv_rows(plan, layout, arrow=True), 5)
    assert csv_rows(plan, layout, arrow=False) == csv_rows(plan, layout, arrow=True)
    print(
        f"  CSV writer, one 2^16 chunk: Python repr {python * 1e3:.0f} ms, Arrow "
        f"{arrow * 1e3:.0f} ms: {python / arrow:.1f}x (same bytes)"
    )


def formats(folder: Path, factors: int, repeats: int) -> None:
    spec = write_chain_spec(folder / f"s{factors}.yaml", 80, 5, factors=factors)
    print(f"2^{factors} = {2**factors:,} variants, 80 actions (16 sub-plans):")
    for fmt in ("text", "json", "csv", "parquet"):
        target = folder / f"out.{fmt}"
        args = [str(spec), "-f", fmt, "-q", "-o", str(target), "--force"]
        runs = [run_command(args) for _ in range(repeats)]
        seconds = float(np.median([r[0] for r in runs]))
        memory = max(r[1] for r in runs)
        size = target.stat().st_size / 1e6
        print(
            f"  {fmt:<8} {seconds:7.1f} s  {seconds / 2**factors * 1e6:5.2f} us/variant  "
            f"peak {memory:6.0f} MB  output {size:9.1f} MB"
        )
        target.unlink()


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        spec16 = storm_part(folder)
        if sys.argv[1:] == ["storm"]:
            return
        writer_alone(spec16)
        formats(folder, 20, 3)
        formats(folder, 24, 1)
        print("time per variant (-f csv, 80 actions):")
        for k in (16, 18, 20, 22):
            spec = write_chain_spec(folder / f"k{k}.yaml", 80, 5, factors=k)
            out = folder / "k.csv"
            seconds, memory = run_command([str(spec), "-f", "csv", "-q", "-o", str(out), "--force"])
            print(
                f"  2^{k}: {seconds:6.1f} s  {seconds / 2**k * 1e6:5.2f} us/variant  "
                f"peak {memory:5.0f} MB"
            )


if __name__ == "__main__":
    main()
