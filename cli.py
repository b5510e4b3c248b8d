"""The ``teleresync`` command line: argument parsing, terminal output and one-line errors.

Library code never prints; this module owns the terminal. Every project error
(``TeleresyncError``) and every usage error is printed as one line on stderr with
exit status 2, and no traceback reaches the user for bad input.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import click
import typer
from rich.console import Console

from teleresync import __version__
from teleresync.errors import InputError, TeleresyncError

app = typer.Typer(
    name="teleresync",
    help="Assisted re-synchronization for haptic teleoperation (Pérez & Rosell).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
console = Console()
err_console = Console(stderr=True)


def _version_callback(value: bool) -> None:
    if value:
        console.print(f"teleresync {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version_callback, is_eager=True, help="Print the version and exit."),
) -> None:
    """Plan, re-synchronize, simulate and view assisted haptic teleoperation."""


# ---------------------------------------------------------------- scenes / plan (issue 3)


@app.command("scenes")
def scenes_cmd() -> None:
    """List the built-in scenes: robot, obstacles, cameras, device and waypoints."""
    from rich.table import Table

    from teleresync.scenes import builtin_scenes, load_scene

    table = Table(title="built-in scenes (teleresync plan --scene NAME)")
    for col in ("scene", "robot", "obstacles", "cameras", "device", "waypoints"):
        table.add_column(col)
    for name in builtin_scenes():
        s = load_scene(name)
        cams = ", ".join(f"{c}*" if c == s.active_camera else c for c in s.cameras)
        table.add_row(name, s.robot.name, str(len(s.obstacles)), cams, s.device.name, str(len(s.waypoints)))
    console.print(table)
    console.print("* active camera at start", style="dim")


# ---------------------------------------------------------------- resync (issue 4)


# ---------------------------------------------------------------- simulate (issue 5)


# ---------------------------------------------------------------- view / figures (issue 6)


# ---------------------------------------------------------------- demo (issue 7)


# ---------------------------------------------------------------- entry point


def main(argv: Optional[list[str]] = None) -> int:
    """Run the CLI; return the exit status (0 success, 2 bad input or failure the user can fix)."""
    try:
        rv = app(args=argv, prog_name="teleresync", standalone_mode=False)
    except TeleresyncError as exc:
        err_console.print(f"error: {exc}", highlight=False, markup=False, soft_wrap=True)
        return 2
    except click.exceptions.UsageError as exc:
        err_console.print(f"error: {exc.format_message()}", highlight=False, markup=False, soft_wrap=True)
        return 2
    except click.exceptions.Abort:
        err_console.print("interrupted", highlight=False)
        return 130
    except KeyboardInterrupt:
        err_console.print("interrupted", highlight=False)
        return 130
    return int(rv or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
