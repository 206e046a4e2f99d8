"""Service settings (``msf-gcs serve``): pydantic-settings, read from ``MSF_GCS_*`` environment variables and the
command line. Built by the caller and passed to ``create_app``: there is no module-level instance."""

from __future__ import annotations

import ipaddress
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from planners.admission import LatticeLimits

__all__ = ["Settings", "is_loopback"]


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback addresses (127.0.0.0/8, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


class Settings(BaseSettings):
    """Everything ``create_app`` needs; field names are the environment variables without the prefix."""

    model_config = SettingsConfigDict(env_prefix="MSF_GCS_", frozen=True, extra="forbid")

    http: str = Field(default="127.0.0.1:8000", description="HOST:PORT to listen on")
    db_url: str = Field(default="sqlite:///msf-gcs.db", description="SQLAlchemy URL (sqlite:/// or postgresql://)")
    vehicles: tuple[str, ...] = Field(default=(), description="vehicle connection strings (udpin:HOST:PORT, ...)")
    scenario: str | None = Field(default=None, description="scenario file stored at start (the embedded map)")
    workers: int = Field(default=2, ge=1, le=64, description="planning worker processes")
    queue_bound: int = Field(default=32, ge=0, le=10_000, description="plans waiting beyond the busy workers")
    plan_timeout_s: float = Field(default=10.0, gt=0.0, le=300.0, description="wall deadline of one plan")
    plan_budget_s: float = Field(
        default=8.0, gt=0.0, le=300.0, description="planning budget: a longer plan ends budget_exhausted (422)"
    )
    max_lattice_nodes: int = Field(
        default=2_000_000, ge=1_000, le=1_000_000_000, description="largest planning lattice (nodes) accepted"
    )
    max_lattice_bytes: int = Field(
        default=1024**3, ge=1_048_576, le=64 * 1024**3, description="largest lattice memory estimate accepted"
    )
    max_body_bytes: int = Field(default=1_048_576, ge=1024, le=64 * 1_048_576, description="request body limit")
    rate_per_s: float = Field(default=50.0, gt=0.0, description="per-key request rate (token bucket refill)")
    rate_burst: int = Field(default=100, ge=1, description="per-key burst (token bucket size)")
    vehicle_timeout_s: float = Field(default=10.0, gt=0.0, le=600.0, description="wait for a vehicle's heartbeat")
    link_time_scale: float = Field(default=1.0, gt=0.0, le=1.0, description="MAVLink timer scale (sim speedup^-1)")
    telemetry_hz: float = Field(default=5.0, gt=0.0, le=50.0, description="stored flight telemetry rate")
    public_url: str | None = Field(default=None, description="base URL printed for the browser view")
    gcs: tuple[str, ...] = Field(default=(), description="MAVLink gateway endpoints for GCSs (udpin:/udpout:/tcpin:)")
    gcs_mission: Literal["plan", "pass"] = Field(default="plan", description="plan GCS uploads, or route only")
    gcs_ack: Literal["vehicle", "planned"] = Field(default="vehicle", description="GCS final ACK: vehicle's or planned")
    gcs_readback: Literal["sparse", "dense"] = Field(default="sparse", description="what a GCS download returns")
    gcs_fence: Literal["pass", "obstacles"] = Field(
        default="pass", description="plan GCS missions around the vehicle's exclusion fence (obstacles), or not"
    )

    @field_validator("http")
    @classmethod
    def _host_port(cls, value: str) -> str:
        host, _, port = value.rpartition(":")
        if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
            raise ValueError(f"must be HOST:PORT with a port in [0, 65535], got {value!r}")
        return value

    @property
    def lattice_limits(self) -> LatticeLimits:
        return LatticeLimits(max_nodes=self.max_lattice_nodes, max_bytes=self.max_lattice_bytes)

    @property
    def http_host(self) -> str:
        return self.http.rpartition(":")[0].strip("[]")

    @property
    def http_port(self) -> int:
        return int(self.http.rpartition(":")[2])
