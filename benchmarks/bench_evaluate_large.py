"""(b) ``evaluate`` on 10,000 actions (2,000 detection actions) against a bare libyaml parse.

Prints the medians (CPU seconds of this process, which a shared machine
disturbs less than wall time) of: yaml.load with libyaml's CSafeLoader (the
floor: merely reading the file), the whole ``evaluate --format csv`` path
in-process (load, checks, evaluation, CSV) and the evaluation alone; then the
scaling over 10^2 ... 10^4 actions, which must be linear.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import yaml
from _common import median_cpu, write_chain_spec

from collabassess.engine.check import load_spec
from collabassess.engine.evaluate import evaluate_spec
from collabassess.report.evaluation import render_csv


def measure(path: Path) -> tuple[float, float, float]:
    text = path.read_text()
    parse = median_cpu(lambda: yaml.load(text, Loader=yaml.CSafeLoader), 5)
    full = median_cpu(lambda: render_csv(evaluate_spec(load_spec(path))), 5)
    spec = load_spec(path)
    evaluation = median_cpu(lambda: evaluate_spec(spec), 5)
    return parse, full, evaluation


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        big = write_chain_spec(Path(tmp) / "big.yaml", 10_000, 5)
        parse, full, evaluation = measure(big)
        print(f"10,000 actions, 2,000 detection actions ({big.stat().st_size / 1024:.0f} KiB)")
        print(f"  libyaml parse (floor): {parse * 1e3:8.1f} ms")
        print(
            f"  evaluate end to end:   {full * 1e3:8.1f} ms  "
            f"ratio {full / parse:.2f} (target <= 1.5)"
        )
        print(f"  of which evaluation:   {evaluation * 1e3:8.1f} ms")
        print("scaling (end to end):")
        previous = None
        for n in (100, 1_000, 10_000):
            path = write_chain_spec(Path(tmp) / f"s{n}.yaml", n, 5)
            _, t, _ = measure(path)
            note = f"  x{t / previous:.1f} for x10 actions" if previous else ""
            print(f"  {n:>6} actions: {t * 1e3:8.1f} ms  {t / n * 1e6:6.1f} us/action{note}")
            previous = t


if __name__ == "__main__":
    main()
