"""The ``legible`` command line. Each concern registers its own subcommands from its module
(``app/cli_*.py``), so this file only assembles them."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import typer  # noqa: E402

from app import cli_robot  # noqa: E402

app = typer.Typer(
    help="Viewpoint-aware legible motion for the xArm6: planners, clips, the 3D viewer and the browser study.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)



@app.callback()
def _root() -> None:
    """Viewpoint-aware legible motion for the xArm6."""


for module in (cli_robot,):
    module.register(app)


def _register_optional() -> None:
    """Subcommand groups of the upper layers (planners, study, viewer)."""
    import importlib

    for name in ("app.cli_planners", "app.cli_evaluate", "app.cli_compare", "app.cli_export", "app.cli_study",
                 "app.cli_view", "app.cli_reproduce"):
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as err:
            if err.name != name:
                raise
            continue
        module.register(app)


_register_optional()


def main() -> None:
    app()


if __name__ == "__main__":
    main()
