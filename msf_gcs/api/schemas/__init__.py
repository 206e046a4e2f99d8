"""Pydantic models of the HTTP edge (only there: the core uses frozen dataclasses)."""

__all__: list[str] = []
