"""Start-up cost: what a fresh interpreter pays before it does any work.

Each line is the median wall time and the median CPU time (user + system) of
9 fresh subprocesses, the interpreter's own start-up included, so the floor is
``python -c pass``, printed first, and ``import numpy`` (which the facade
needs for every function) the floor of the statistics facade (on a shared
machine the CPU time is the steadier figure); then,
for the statistics facade, whether networkx, pydantic or the engine were
loaded.  Then ``validate`` on each bundled spec, in CPU seconds and as a ratio
to ``--help`` (the same interpreter, typer and the command table, doing no
work), beside the floor of what validating needs at all: numpy (the plan
reduction), pydantic (the spec models), typer and PyYAML.  The commands run
OpenBLAS on one thread unless the user sets a thread count (its pool's start
doubles numpy's import CPU), so those floors are printed both ways.

The subprocesses may write bytecode (``PYTHONDONTWRITEBYTECODE`` is dropped)
and each case is run once before it is timed, as an installed package runs:
otherwise every run would compile every module from source.
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUNS = 9

#: Modules a light import must not bring in.
HEAVY = ("networkx", "pydantic", "collabassess.engine")

#: OpenBLAS on one thread, as the commands run it (a thread count set by the user wins there).
ONE_THREAD = {"OPENBLAS_NUM_THREADS": "1"}
#: Label: (interpreter arguments, environment added to the inherited one).
CASES: dict[str, tuple[list[str], dict[str, str]]] = {
    "python -c pass": (["-c", "pass"], {}),
    "import numpy": (["-c", "import numpy"], {}),
    "import numpy, one BLAS thread": (["-c", "import numpy"], ONE_THREAD),
    "import collabassess.stats": (["-c", "import collabassess.stats"], {}),
    "collabassess --help": (["-m", "collabassess", "--help"], {}),
    "numpy, pydantic, typer, yaml": (["-c", "import numpy, pydantic, typer, yaml"], {}),
    "the same, one BLAS thread": (["-c", "import numpy, pydantic, typer, yaml"], ONE_THREAD),
}
SPECS = sorted((ROOT / "specs").glob("*.yaml"))


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _median_seconds(args: list[str], extra: dict[str, str] | None = None) -> tuple[float, float]:
    """(wall, CPU) medians of ``RUNS`` fresh interpreters running ``args``."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), **(extra or {})}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    subprocess.run([sys.executable, *args], env=env, cwd=ROOT, capture_output=True, check=False)
    wall, cpu = [], []
    for _ in range(RUNS):
        cpu_before, start = _children_cpu(), time.perf_counter()
        subprocess.run([sys.executable, *args], env=env, cwd=ROOT, capture_output=True, check=False)
        wall.append(time.perf_counter() - start)
        cpu.append(_children_cpu() - cpu_before)
    return statistics.median(wall), statistics.median(cpu)


def _loaded_heavy() -> list[str]:
    probe = (
        f"import sys, collabassess.stats; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", probe],
        env=env,
        cwd=ROOT,  # python -c puts the working folder first on sys.path
        capture_output=True,
        text=True,
        check=True,
    )
    return done.stdout.split()


def main() -> None:
    cpu_of = {}
    for label, (args, extra) in CASES.items():
        wall, cpu = _median_seconds(args, extra)
        cpu_of[label] = cpu
        print(f"{label:<38} wall {wall:.3f} s  CPU {cpu:.3f} s  (medians of {RUNS})")
    help_cpu = cpu_of["collabassess --help"]
    for spec in SPECS:
        wall, cpu = _median_seconds(["-m", "collabassess", "validate", str(spec)])
        print(
            f"validate {spec.name:<29} wall {wall:.3f} s  CPU {cpu:.3f} s  "
            f"{cpu / help_cpu:.2f}x --help"
        )
    heavy = _loaded_heavy()
    found = ", ".join(heavy) if heavy else "none"
    print(f"of {', '.join(HEAVY)}, import collabassess.stats loads: {found}")


if __name__ == "__main__":
    main()
