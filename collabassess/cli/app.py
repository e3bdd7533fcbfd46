"""The ``collabassess`` command line: one thin module per command.

Each command's module is imported, and its options built, only when that
command is asked for: a run of ``collabassess evaluate`` does not pay for the
other eleven (their imports and Typer's conversion of their options, about a
tenth of a second of every start).  The tool's ``--help``, the completion of a
command's name and the generated reference list every command and so build
them all; ``collabassess evaluate --help`` or completing one of its options
builds only ``evaluate``.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable, Iterator, MutableMapping
from typing import Annotated, Any

import typer
from typer.core import TyperGroup

from collabassess._version import __version__

__all__ = [
    "BLAS_THREAD_VARIABLES",
    "cli_reference_markdown",
    "command_help",
    "command_names",
    "main",
]

#: Every command, in --help order, and the module under ``collabassess.cli`` that defines it
#: (its ``register(app)`` adds it).  A test checks the table against the modules.
COMMAND_MODULES: dict[str, str] = {
    "validate": "validate_cmd",
    "evaluate": "evaluate_cmd",
    "whatif": "whatif_cmd",
    "anova": "anova_cmd",
    "ttest": "ttest_cmd",
    "compare": "compare_cmd",
    "trials": "trials_cmd",
    "ingest": "ingest_cmd",
    "report": "report_cmd",
    "export": "export_cmd",
    "schema": "schema_cmd",
    "simulate": "simulate_cmd",
}

#: How every Typer app of the tool renders: plain help text, Python's own tracebacks
#: (the CLI maps errors to exit codes itself), no rich markup.
_RENDERING: dict[str, Any] = {"pretty_exceptions_enable": False, "rich_markup_mode": None}

#: The variables OpenBLAS reads its thread count from; one set by the user wins.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


class _CommandsOnDemand(MutableMapping[str, Any]):
    """The group's commands by name; a command is built the first time it is looked up.

    The names are known up front (``collabassess evalute`` is still answered
    "Did you mean 'evaluate'?" without building anything); iterating over the
    values, as --help does, builds every command.
    """

    def __init__(self, build: Callable[[str], Any], names: list[str]) -> None:
        self._build = build
        self._names = names
        self._built: dict[str, Any] = {}

    def __getitem__(self, name: str) -> Any:
        if name not in self._names:
            raise KeyError(name)
        if name not in self._built:
            self._built[name] = self._build(name)
        return self._built[name]

    def get(self, name: str, default: Any = None) -> Any:
        """The command ``name``, or ``default`` when there is none by that name.

        Mapping's own ``get`` would also answer ``default`` for a ``KeyError``
        raised while the command is being built, turning a broken command
        module into "No such command"; this one lets that error through.
        """
        return self[name] if name in self._names else default

    def __setitem__(self, name: str, command: Any) -> None:
        if name not in self._names:
            self._names.append(name)
        self._built[name] = command

    def __delitem__(self, name: str) -> None:
        if name not in self._names:
            raise KeyError(name)
        self._names.remove(name)
        self._built.pop(name, None)

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._names))

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._names


def built_command(name: str) -> Any:
    """The Click command (or group) ``name``, built from its module alone."""
    module = importlib.import_module(f"collabassess.cli.{COMMAND_MODULES[name]}")
    holder = typer.Typer(add_completion=False, **_RENDERING)
    holder.callback()(_no_options)  # a callback keeps the holder a group of one
    module.register(holder)
    return typer.main.get_command(holder).commands[name]  # type: ignore[attr-defined]


def _no_options() -> None:
    """A group of one command."""


class _LazyGroup(TyperGroup):
    """The ``collabassess`` group, its commands built on demand."""

    def __init__(self, **attrs: Any) -> None:
        super().__init__(**attrs)
        on_demand = _CommandsOnDemand(built_command, list(COMMAND_MODULES))
        for name, command in self.commands.items():  # any registered on ``app`` itself
            on_demand[name] = command
        self.commands = on_demand


app = typer.Typer(
    name="collabassess",
    cls=_LazyGroup,
    help="Task-level performance assessment of collaborative robot systems: "
    "task plans -> CTMC -> Average Product Rate, economics and cross-analysis.",
    no_args_is_help=True,
    add_completion=True,
    context_settings={"help_option_names": ["-h", "--help"]},
    **_RENDERING,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"collabassess {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """collabassess: decide between robot configurations with numbers."""


def main() -> None:
    """The ``collabassess`` entry point (``python -m collabassess`` too).

    The program name is fixed, so that shell completion reads
    ``_COLLABASSESS_COMPLETE`` however the tool was started.
    """
    _one_blas_thread()
    _no_pydantic_plugins()
    app(prog_name="collabassess")


def _one_blas_thread() -> None:
    """Run the command's BLAS on one thread, unless the user chose a thread count.

    Starting OpenBLAS's thread pool doubles the CPU cost of importing numpy
    (about 0.07 s on the development machine, a fifth of a ``validate``), and
    the pool buys nothing here: the largest dense solve, blocked GTH at the
    2,000-state limit, is as fast on one thread as on two (on the 2-core
    development machine), and the tool's parallelism on one machine is its
    worker processes (``--jobs``), which inherit the setting instead of
    oversubscribing the cores.  Dask workers started elsewhere keep their own
    environment.  Once numpy is loaded the variable no longer matters, so the
    environment is then left as it is.
    """
    if "numpy" in sys.modules or any(name in os.environ for name in BLAS_THREAD_VARIABLES):
        return
    os.environ["OPENBLAS_NUM_THREADS"] = "1"


def _no_pydantic_plugins() -> None:
    """Validate specs with the models as written: no third-party pydantic plugin.

    A plugin installed in the same environment for another program (pydantic
    finds them through package entry points) would wrap every spec model's
    validator; finding none still costs a scan of every installed package's
    metadata at start-up.  A user who sets ``PYDANTIC_DISABLE_PLUGINS`` keeps
    their own choice.
    """
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    if _plugins_disabled() and _PLUGIN_LOADER not in sys.modules:
        sys.modules[_PLUGIN_LOADER] = _plugin_loader_stand_in()


#: pydantic's plugin loader; it imports ``importlib.metadata`` (about 0.012 s CPU,
#: email parsing included) even where plugins are off and it returns no plugin.
_PLUGIN_LOADER = "pydantic.plugin._loader"


def _plugins_disabled() -> bool:
    """Pydantic's own test of ``PYDANTIC_DISABLE_PLUGINS`` for "no plugin at all"."""
    return os.environ.get("PYDANTIC_DISABLE_PLUGINS") in ("__all__", "1", "true")


def _plugin_loader_stand_in() -> Any:
    """A module that answers pydantic's ``get_plugins()`` with no plugin while they are off.

    pydantic asks its loader for the plugins each time it builds a validator;
    with plugins off the loader answers ``()`` before reading any package
    metadata, so this stand-in gives the same answer without importing what
    the loader imports.  Should plugins be turned on later in the process, or
    pydantic ask the loader for any other name, the real loader is imported
    in its place and answers (a test holds the two to one answer).
    """
    import types

    def real() -> Any:
        sys.modules.pop(_PLUGIN_LOADER, None)
        return importlib.import_module(_PLUGIN_LOADER)

    def get_plugins() -> Any:
        return () if _plugins_disabled() else real().get_plugins()

    def __getattr__(name: str) -> Any:
        if name.startswith("__"):  # the import system asking whether it is a package
            raise AttributeError(name)
        return getattr(real(), name)

    stand_in = types.ModuleType(_PLUGIN_LOADER, "no pydantic plugin while they are off")
    stand_in.get_plugins = get_plugins  # type: ignore[attr-defined]
    stand_in.__getattr__ = __getattr__  # type: ignore[method-assign]
    return stand_in


def command_names() -> list[str]:
    """Every command as typed after ``collabassess``, groups' subcommands too, in --help order.

    ``simulate`` is followed by ``simulate pih`` and ``simulate masking``.
    """
    names = []
    for name in COMMAND_MODULES:
        names.append(name)
        subcommands = getattr(built_command(name), "commands", {})
        names += [f"{name} {sub}" for sub in subcommands]
    return names


def command_help(name: str | None) -> str:
    """The --help text of a command (``"simulate pih"`` for a subcommand; None: the tool).

    Rendered at a fixed width of 100 columns, without colour.
    """
    import contextlib
    import io
    import os

    buffer = io.StringIO()
    saved = {key: os.environ.get(key) for key in ("COLUMNS", "NO_COLOR", "FORCE_COLOR")}
    os.environ |= {"COLUMNS": "100", "NO_COLOR": "1"}
    os.environ.pop("FORCE_COLOR", None)
    try:
        with contextlib.redirect_stdout(buffer), contextlib.suppress(SystemExit):
            app(
                [*(name.split() if name else []), "--help"],
                prog_name="collabassess",
                standalone_mode=False,
            )
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    return buffer.getvalue().rstrip() + "\n"


_TERMINAL = """\
## The terminal

- Colour: on standard error, warnings are yellow and errors red; on standard output the
  text tables have bold titles and headers. Colour is used when the stream is a terminal
  (and `TERM` is not `dumb`). `NO_COLOR` set to any non-empty value turns it off;
  `FORCE_COLOR` set to any non-empty value turns it on even into a pipe or a file
  (`NO_COLOR` wins when both are set). JSON, CSV and Markdown never carry colour.
- Width of the text tables: `COLUMNS` when it is set to a number (at least 40); otherwise
  the terminal's width on a terminal, and 120 columns when standard output is a pipe or a
  file, so that what a script reads does not depend on the window. A table written with
  `-o FILE` is always 120 columns wide and has no colour.
- `-` means standard output for `-o/--output FILE`. Options that write a folder or a
  second file (`report -o`, `simulate ... -o`, `--plot`, `--subplan-times`,
  `--save-draws`) refuse `-` with exit 2, instead of creating a file named `-`.
- Shell completion: `collabassess --install-completion` (bash, zsh, fish, PowerShell).
  Besides commands, options and choices, it completes the task-plan ids of the spec on
  the line (`--task-plan`), `FACTOR=on|off` for its strategies (`--where`, `--variant`),
  the sub-plans SP1 ... SPm of the chosen plan (`whatif --subplan`), and the header columns
  of the CSV on the line (`anova --factors A,B,...`, `--by`, `--response`, `--group`).
- Threads: the commands run numpy's linear algebra (OpenBLAS) on one thread, as if
  `OPENBLAS_NUM_THREADS=1` were set; `OPENBLAS_NUM_THREADS`, `GOTO_NUM_THREADS` or
  `OMP_NUM_THREADS` set by you wins. Starting OpenBLAS's thread pool costs CPU at every
  start, the largest dense solve (2,000 states) was no faster on two threads on a 2-core
  machine (`benchmarks/bench_explicit_solve.py` prints both), and the tool's own
  parallelism on one machine is its worker processes (`--jobs`), which inherit the
  setting. Dask workers (`--scheduler`) run in their own environment.
- Pydantic plugins: the spec models validate without third-party pydantic plugins, as if
  `PYDANTIC_DISABLE_PLUGINS=__all__` were set, so that a plugin installed for another
  program neither changes nor slows the check of a spec; a `PYDANTIC_DISABLE_PLUGINS` you
  set wins (set it empty to let every plugin load).
"""


def cli_reference_markdown() -> str:
    """docs/cli.md, generated from the commands' own --help (a test keeps it in step)."""
    lines = [
        "# Command-line reference (generated)",
        "",
        "Exit codes: 0 success; 1 validation findings (`validate`); 2 unusable input "
        "(unreadable file, invalid spec or CSV, bad option); 3 internal error.",
        "",
        _TERMINAL,
        "```text",
        command_help(None).rstrip(),
        "```",
        "",
    ]
    for name in command_names():
        lines += [f"## collabassess {name}", "", "```text", command_help(name).rstrip(), "```", ""]
    return "\n".join(lines)
