"""The OpenAPI schema tells the truth: schemathesis with every check (`--checks all`) against the
running service (a real uvicorn on loopback) reports nothing. It is given a real study,
participant, trial and clip, so its requests reach the endpoints' logic instead of 404s."""

import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from sqlmodel import Session, select
from study_helpers import catalogue_without_videos, fast_study, free_port, start_server

from study.db import make_engine
from study.models import Clip

TOKEN = "schema-token"
# A small budget per operation keeps the run near a minute on a loaded 2-core machine.
MAX_EXAMPLES = 12

CONFIG = """
[parameters]
"path.slug" = "paper"
"path.participant_id" = "{participant}"
"path.trial_id" = "{trial}"
"path.clip_id" = "{clip}"

# Schema-valid input that this trial's state or clip rules out (a colour the clip does not
# show, a pause past its end, an answer out of order) is refused with the documented 422 or 409.
[checks.positive_data_acceptance]
expected-statuses = ["2xx", "401", "403", "404", "409", "422", "429"]
"""


def test_schemathesis_finds_no_contract_violation(tmp_path):
    cli = shutil.which("schemathesis", path=str(Path(sys.executable).parent))
    if cli is None:
        pytest.skip("schemathesis is not installed (it is in the test extra: pip install -e '.[test]')")
    url = f"sqlite:///{tmp_path / 'study.db'}"
    engine = make_engine(url)
    catalogue_without_videos(engine, fast_study(), tmp_path / "clips", duration=4.0)
    with Session(engine) as s:
        clip = s.exec(select(Clip)).first().id
    port = free_port()
    server = start_server(tmp_path, port, TOKEN, url)
    base = f"http://127.0.0.1:{port}"
    try:
        with httpx.Client(base_url=base) as http:
            participant = http.post("/api/studies/paper/sessions", json={}).json()["participant_id"]
            http.post(f"/api/sessions/{participant}/consent")
            trial = http.get(f"/api/sessions/{participant}/trial").json()["trial_id"]
        config = tmp_path / "schemathesis.toml"
        config.write_text(CONFIG.format(participant=participant, trial=trial, clip=clip))
        # One worker: with two, schemathesis's threads parse lambdas' source at once, and
        # CPython 3.11's ast.parse is not thread-safe ("SystemError: AST constructor recursion
        # depth mismatch" inside hypothesis, which a faster server made happen every run).
        run = subprocess.run([cli, "--config-file", str(config), "--no-color", "run", f"{base}/api/openapi.json",
                              "--checks", "all", "-H", f"Authorization: Bearer {TOKEN}", "--workers", "1",
                              "--max-examples", str(MAX_EXAMPLES), "--seed", "1", "--request-timeout", "30"],
                             capture_output=True, text=True, timeout=300, cwd=tmp_path)
    finally:
        server.kill()
        server.wait(10)
    report = run.stdout[-6000:] + run.stderr[-2000:]
    assert run.returncode == 0, report
    assert "No issues found" in run.stdout or " 0 failures" in run.stdout or "passed" in run.stdout, report
