"""The REST API of ``msf-gcs serve``: ``create_app(settings)`` (see ``app.py``)."""

from msf_gcs.api.app import create_app

__all__ = ["create_app"]
