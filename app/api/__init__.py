"""The study's web service (FastAPI): participant pages and API, researcher dashboard and API."""

from app.api.main import create_app  # noqa: F401
from app.api.settings import Settings  # noqa: F401
