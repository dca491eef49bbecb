"""Entry point of the ``mechacell`` console command."""

from __future__ import annotations

import typer

from .. import __version__
from . import awh, cache, cell, chatter, design, ik, modal, piezo, reproduce, robot, spindle
from ._common import EXIT_EPILOG
from ._progress import setup_progress

app = typer.Typer(help="mechacell: piezo active vibration control and learned robot inverse "
                       "kinematics for the robotic milling cell.",
                  no_args_is_help=True, pretty_exceptions_enable=False, epilog=EXIT_EPILOG,
                  rich_markup_mode=None)
app.add_typer(piezo.app, name="piezo")
app.add_typer(awh.app, name="awh")
app.add_typer(spindle.app, name="spindle")
app.add_typer(robot.app, name="robot")
app.add_typer(ik.app, name="ik")
app.add_typer(chatter.app, name="chatter")
app.add_typer(modal.app, name="modal")
app.add_typer(design.app, name="design")
app.add_typer(cache.app, name="cache")
app.add_typer(cell.app, name="cell")
app.command("reproduce")(reproduce.reproduce_cmd)


def _version(value: bool):
    if value:
        typer.echo(f"mechacell {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print the version and exit")):
    """mechacell command line."""
    setup_progress()


def main() -> None:
    app()


if __name__ == "__main__":
    main()
