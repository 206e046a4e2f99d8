"""One router per resource (FastAPI "bigger applications")."""

__all__: list[str] = []
