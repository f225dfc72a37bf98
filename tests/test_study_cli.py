"""The CLI: `legible serve` and `legible clips build` exist and refuse bad study files clearly."""

from typer.testing import CliRunner

from app.cli import app

runner = CliRunner()


def test_commands_are_registered():
    result = runner.invoke(app, ["serve", "--help"])
    assert result.exit_code == 0 and "--port" in result.output and "--host" in result.output
    assert runner.invoke(app, ["clips", "build", "--help"]).exit_code == 0


def test_bad_study_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[study]\nslug = "x"\n[design]\nplanners = ["teleport"]\n')
    result = runner.invoke(app, ["clips", "build", "--study", str(bad), "--data-dir", str(tmp_path)])
    assert result.exit_code != 0 and "teleport" in result.output
    result = runner.invoke(app, ["serve", "--study", str(tmp_path / "absent.toml"), "--data-dir", str(tmp_path)])
    assert result.exit_code != 0 and "does not exist" in result.output
