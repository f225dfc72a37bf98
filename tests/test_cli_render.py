"""`legible render` end to end: the command writes a clip that decodes to the right frames."""

import pytest
from typer.testing import CliRunner

from app.cli import app
from robot.render import probe_clip


def test_render_command_writes_a_decodable_clip(tmp_path):
    out = tmp_path / "reach.mp4"
    result = CliRunner().invoke(app, ["render", "--viewpoint", "top", "-o", str(out),
                                      "--width", "320", "--height", "240", "--fps", "25"])
    assert result.exit_code == 0, result.output
    probe = probe_clip(out)
    assert probe["frames"] == 100 and (probe["width"], probe["height"]) == (320, 240)
    assert probe["duration"] == pytest.approx(4.0)


@pytest.mark.parametrize("args, message", [
    (["--viewpoint", "north"], "neither a preset"),
    (["--width", "333"], "multiple of 16"),
    (["-o", "clip.gif"], ".mp4"),
])
def test_render_command_explains_bad_input(tmp_path, args, message):
    args = ["render", *args] + ([] if "-o" in args else ["-o", str(tmp_path / "x.mp4")])
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2
    assert message in " ".join(result.output.split())
