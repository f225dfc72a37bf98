"""``legible view``: the researcher's 3D viewer (a viser server; open its URL in a browser)."""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path

import typer
from rich.console import Console

from robot.paths import runtime_dir

console = Console()


def register(app: typer.Typer) -> None:
    @app.command("view")
    def view(
        host: str = typer.Option("127.0.0.1", help="address to listen on: this machine only by default, like "
                                 "`legible serve`; 0.0.0.0 opens the viewer to every interface"),
        port: int = typer.Option(8080, help="port; the next free one is taken if it is busy (0: any free port)"),
        planner: str = typer.Option("straight", help="planner shown first: straight, expert, bc, sac, rlmix"),
        viewpoint: str = typer.Option("side", help="observer shown first: side, top or custom"),
        seed: int | None = typer.Option(None, help="start on the scenario sampled with this seed; default: the paper's demo"),
        rate: float = typer.Option(60.0, min=1.0, max=240.0, help="scene updates per second while playing"),
        clip_dir: Path = typer.Option(runtime_dir() / "runtime" / "clips_viewer", help="where 'Save clip' writes"),
        play: bool = typer.Option(False, "--play/--no-play", help="start playing at once"),
    ) -> None:
        """Start the 3D viewer: inspect motions per planner, viewpoint and scenario in the browser."""
        from app.viewer import ViewerApp, ViewerConfig

        try:
            config = ViewerConfig(host=host, port=port, planner=planner, viewpoint=viewpoint,
                                  scenario=0 if seed is None else 2, seed=seed or 0, frame_rate=rate,
                                  clip_dir=clip_dir, autoplay=play)
            with console.status("building the scene and planning the first motion..."):
                viewer = ViewerApp(config).start()
        except ValueError as err:
            raise typer.BadParameter(str(err)) from None
        # SIGTERM (a service manager, `kill`) stops the viewer as cleanly as Ctrl+C does.
        stopping = threading.Event()
        signal.signal(signal.SIGTERM, lambda *_: stopping.set())
        for url in viewer.urls:
            console.print(f"[green]viewer running[/] at [bold]{url}[/]")
        console.print("press Ctrl+C to stop")
        try:
            while not stopping.wait(1.0):
                pass
        except KeyboardInterrupt:
            pass
        finally:
            # A second Ctrl+C while the running job ends would leave its thread behind at exit.
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            console.print("stopping (waiting for the running job)...")
            finished = viewer.stop()
            console.print("viewer stopped")
        if not finished:  # ending normally with a thread inside native code aborts the process
            os._exit(1)
