"""The study service's one settings object (pydantic-settings): every environment variable the
service reads is read here, once. Secrets (the researcher token, the colour secret) live as
owner-only files in the data directory unless the environment gives them."""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
from pathlib import Path

from pydantic import AliasChoices, Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from robot.paths import runtime_dir, shipped

TOKEN_ENV = "LEGIBLE_STUDY_TOKEN"
MAX_BODY_BYTES = 16 * 1024
STATIC_DIR = shipped("static")


def _stored_secret(path: Path) -> tuple[str, bool]:
    """The secret in ``path``, or a new one written there owner-only; (secret, just generated)."""
    if path.exists() and path.read_text().strip():
        return path.read_text().strip(), False
    path.parent.mkdir(parents=True, exist_ok=True)
    value = secrets.token_urlsafe(24)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(value + "\n")
    return value, True


class Settings(BaseSettings):
    """Environment: ``LEGIBLE_<FIELD>`` for every field (e.g. ``LEGIBLE_DATA_DIR``), plus
    ``DATABASE_URL`` and ``LEGIBLE_STUDY_TOKEN``."""

    model_config = SettingsConfigDict(env_prefix="LEGIBLE_", populate_by_name=True, extra="ignore")

    # LEGIBLE_DATA_DIR moves it (robot.paths.runtime_dir: ./data by default)
    data_dir: Path = Field(default_factory=runtime_dir)
    # None: SQLite at data_dir/study.db.
    database_url: str | None = Field(default=None, validation_alias=AliasChoices(
        "DATABASE_URL", "LEGIBLE_DATABASE_URL"))
    database_schema: str | None = None  # PostgreSQL schema (tests, several deployments)
    # None: data_dir/token (generated once, owner-only).
    token: str | None = Field(default=None, validation_alias=AliasChoices(TOKEN_ENV))
    # None: data_dir/color_secret (generated once, owner-only). Decides which colour version
    # of the clips each participant sees, so colours are not predictable from the public study file.
    color_secret: str | None = None
    default_study: str = "paper"
    max_body_bytes: int = MAX_BODY_BYTES
    static_dir: Path = STATIC_DIR
    # New sessions one client (IP address) may start, in the `limits` library's notation
    # ("30/minute", "100/hour"); "" turns the limit off. Per worker process.
    session_rate_limit: str = "30/minute"
    # SQLite only: FULL (every answer on disk before it is acknowledged, even across a power
    # cut) or NORMAL (safe across a crash of the server, not of the machine; much faster commits).
    sqlite_synchronous: str = "FULL"
    # Threads that run the participant endpoints' database work, per worker process.
    db_threads: int = Field(default=8, ge=1, le=64)
    token_generated: bool = Field(default=False, exclude=True)

    @property
    def clips_dir(self) -> Path:
        return Path(self.data_dir) / "clips"

    @property
    def token_path(self) -> Path:
        return Path(self.data_dir) / "token"

    def resolved_database_url(self) -> str:
        from study.db import default_database_url

        return self.database_url or default_database_url(self.data_dir)

    def resolve_token(self) -> str:
        """The researcher token: given (or from the environment), from ``data/token``, or
        generated now and stored there (readable by the owner only)."""
        if not self.token:
            self.token, self.token_generated = _stored_secret(self.token_path)
        return self.token

    def resolve_color_secret(self) -> str:
        if not self.color_secret:
            self.color_secret, _ = _stored_secret(Path(self.data_dir) / "color_secret")
        return self.color_secret

    def color_bit(self, slug: str) -> int:
        """One bit per study from the colour secret: participant k sees colour version
        (k mod 2) XOR this bit, so about half see each, in an order no outsider can know."""
        digest = hmac.new(self.resolve_color_secret().encode(), slug.encode(), hashlib.sha256).digest()
        return digest[0] & 1
