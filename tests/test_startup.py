"""What ``validate`` loads: the checks, not the what-if, money, sweep or concurrent engines.

The concurrent engine (and the simulator beside it) is needed only where the
semantics-gap check has a structure with parallel lanes to solve.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Loaded by no validation of a spec (networkx by no command at all: it is a test oracle).
NEVER = ("collabassess.analysis", "collabassess.engine.sweep", "collabassess.export", "networkx")
#: Loaded only for a structure with parallel lanes.
LANES = ("collabassess.engine.concurrent", "collabassess.markov.montecarlo")


def _loaded_after_validating(spec: str) -> set[str]:
    probe = (
        "import sys\n"
        "from collabassess.engine.check import validate_files\n"
        f"outcome = validate_files([{spec!r}])\n"
        "assert not outcome.unusable\n"
        "print(' '.join(sys.modules))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True
    )
    return set(done.stdout.split())


def _under(modules: set[str], prefixes: tuple[str, ...]) -> list[str]:
    return sorted(m for m in modules if m.startswith(prefixes))


@pytest.mark.parametrize(
    ("spec", "lanes"),
    [("specs/non-collaboration.yaml", False), ("specs/hrc-direct.yaml", True)],
)
def test_validate_loads_only_what_the_check_needs(spec: str, lanes: bool) -> None:
    loaded = _loaded_after_validating(spec)
    assert "collabassess.plan.checks" in loaded  # the probe did validate
    assert _under(loaded, NEVER) == []
    assert bool(_under(loaded, LANES)) is lanes


def _run_in_process(argv: list[str]) -> tuple[str, set[str]]:
    """The command's stdout and the modules it left loaded (run by ``main`` in a fresh process)."""
    probe = (
        "import sys\n"
        "from collabassess.cli.app import main\n"
        f"sys.argv = ['collabassess', *{argv!r}]\n"
        "try:\n"
        "    main()\n"
        "except SystemExit:\n"
        "    pass\n"
        "print('loaded:', *sys.modules, file=sys.stderr)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True
    )
    last = done.stderr.splitlines()[-1]
    assert last.startswith("loaded:"), done.stderr
    return done.stdout, set(last.split()[1:])


def test_an_evaluation_loads_no_networkx() -> None:
    """The plan's graph is its own (plan/dag.py); networkx stays a test dependency."""
    out, loaded = _run_in_process(["evaluate", "specs/pih.yaml", "--semantics", "concurrent"])
    assert "Verdict" in out
    assert "collabassess.engine.evaluate" in loaded and _under(loaded, ("networkx",)) == []


@pytest.mark.parametrize(
    ("spec", "lanes"),
    [("specs/pih.yaml", True), ("specs/non-collaboration.yaml", False)],
)
def test_a_csv_sweep_loads_no_json_layer_uncertainty_engine_or_arrow_compute(
    tmp_path: Path, spec: str, lanes: bool
) -> None:
    """A sweep to CSV needs the evaluation and Arrow's CSV writer, nothing of the rest.

    ``pyarrow.compute`` alone costs 0.12 s CPU to import (it wraps several hundred
    functions); the writer calls the same kernels through ``pyarrow._compute``.
    Under the thesis semantics the concurrent engine and the simulator load
    only for a plan with parallel lanes (whose check solves the concurrent
    chain), and no other command's module loads.
    """
    pytest.importorskip("pyarrow")
    target = tmp_path / "sweep.csv"
    argv = ["evaluate", spec, "-f", "csv", "-q", "-o", str(target)]
    _, loaded = _run_in_process(argv)
    assert target.read_text().startswith("task_plan,") and "pyarrow.csv" in loaded
    unwanted = ("pyarrow.compute", "collabassess.report.documents", "collabassess.engine.inputs")
    assert _under(loaded, unwanted) == []
    assert bool(_under(loaded, (*LANES, "collabassess.markov.concurrent"))) is lanes
    commands = [m for m in loaded if m.startswith("collabassess.cli.") and m.endswith("_cmd")]
    assert commands == ["collabassess.cli.evaluate_cmd"]


#: ``collabassess validate specs/non-collaboration.yaml`` run by ``main`` in a probe process.
VALIDATE_BY_MAIN = (
    "import sys\n"
    "from collabassess.cli.app import main\n"
    "sys.argv = ['collabassess', 'validate', 'specs/non-collaboration.yaml']\n"
    "try:\n"
    "    main()\n"
    "except SystemExit:\n"
    "    pass\n"
)


def _blas_threads_after_validating(environment: dict[str, str]) -> list[int]:
    probe = (
        VALIDATE_BY_MAIN + "import threadpoolctl\n"
        "pools = threadpoolctl.threadpool_info()\n"
        "print(*[p['num_threads'] for p in pools if p['internal_api'] == 'openblas'])\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        env=environment,
    )
    return [int(n) for n in done.stdout.splitlines()[-1].split()]


def test_a_command_runs_blas_on_one_thread_unless_the_user_set_a_count() -> None:
    """Starting OpenBLAS's pool costs CPU at every start and buys nothing here."""
    import os

    from collabassess.cli.app import BLAS_THREAD_VARIABLES

    plain = {k: v for k, v in os.environ.items() if k not in BLAS_THREAD_VARIABLES}
    threads = _blas_threads_after_validating(plain)
    assert threads and set(threads) == {1}  # numpy's OpenBLAS, scipy's if loaded
    for variable in BLAS_THREAD_VARIABLES:
        assert set(_blas_threads_after_validating({**plain, variable: "2"})) == {2}, variable


def _pydantic_plugin_calls(
    tmp_path: Path, environment: dict[str, str], script: str = VALIDATE_BY_MAIN
) -> int:
    """How many validators a pydantic plugin saw while ``script`` (``validate``) ran."""
    (tmp_path / "probe_plugin.py").write_text(
        "from pathlib import Path\n"
        "class _Probe:\n"
        "    def new_schema_validator(self, *args, **kwargs):\n"
        f"        with open({str(tmp_path / 'calls')!r}, 'a') as calls:\n"
        "            calls.write('x')\n"
        "        return None, None, None\n"
        "plugin = _Probe()\n"
    )
    metadata = tmp_path / "probe_plugin-0.dist-info"
    metadata.mkdir(exist_ok=True)
    (metadata / "METADATA").write_text("Metadata-Version: 2.1\nName: probe-plugin\nVersion: 0\n")
    (metadata / "entry_points.txt").write_text("[pydantic]\nprobe = probe_plugin:plugin\n")
    (tmp_path / "calls").write_text("")
    subprocess.run(
        [sys.executable, "-c", script],
        cwd=ROOT,
        check=True,
        capture_output=True,
        env={**environment, "PYTHONPATH": str(tmp_path)},
    )
    return len((tmp_path / "calls").read_text())


def test_a_command_validates_specs_without_third_party_pydantic_plugins(tmp_path: Path) -> None:
    """A plugin installed for another program neither wraps nor slows the spec models.

    The same probe plugin is seen when the user opts in (an empty
    ``PYDANTIC_DISABLE_PLUGINS``), so the first count is not zero by accident.
    """
    import os

    plain = {k: v for k, v in os.environ.items() if k != "PYDANTIC_DISABLE_PLUGINS"}
    assert _pydantic_plugin_calls(tmp_path, plain) == 0
    assert _pydantic_plugin_calls(tmp_path, {**plain, "PYDANTIC_DISABLE_PLUGINS": ""}) > 0


#: After ``validate``: were the package-metadata readers loaded at all?  (Not asked
#: where the code is mutmut's copy: its trampolines import mutmut, which reads metadata.)
_METADATA_LOADED = VALIDATE_BY_MAIN + (
    "assert 'importlib.metadata' not in sys.modules or 'mutmut' in sys.modules, 'read'\n"
)

#: The stand-in loader put in place, then plugins turned on in the same process.
_PLUGINS_TURNED_ON_LATER = (
    "import os, sys\n"
    "from collabassess.cli import app\n"
    "app._no_pydantic_plugins()\n"
    "assert type(sys.modules['pydantic.plugin._loader']).__name__ == 'module'\n"
    "from pydantic import TypeAdapter\n"
    "TypeAdapter(int)\n"  # plugins off: no call
    "os.environ['PYDANTIC_DISABLE_PLUGINS'] = ''\n"
    "TypeAdapter(float)\n"  # on: the real loader finds the probe
    "import pydantic.plugin._loader as loader\n"
    "assert loader.PYDANTIC_ENTRY_POINT_GROUP == 'pydantic'\n"
    "assert hasattr(loader, 'entry_points'), 'the real loader is in place'\n"
)


def test_with_plugins_off_no_package_metadata_is_read(tmp_path: Path) -> None:
    """pydantic's plugin loader (and its ``importlib.metadata``) is not loaded at all.

    With plugins off the loader answers "no plugin" without reading any
    metadata; the CLI's stand-in gives that answer without importing it.
    The second script turns plugins on after the stand-in is in place: the
    real loader takes over, finds the probe plugin and answers any other
    name, so the stand-in never changes what pydantic does.
    """
    import os

    plain = {k: v for k, v in os.environ.items() if k != "PYDANTIC_DISABLE_PLUGINS"}
    assert _pydantic_plugin_calls(tmp_path, plain, _METADATA_LOADED) == 0
    assert _pydantic_plugin_calls(tmp_path, plain, _PLUGINS_TURNED_ON_LATER) == 1
