"""Plan requests and the ``msf-plan/1`` answer (``msf_gcs.plan_file``)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from msf_gcs.api.schemas.scenario import ScenarioDoc

__all__ = ["PlanDoc", "PlanList", "PlanParams", "PlanRequestDoc", "PlanRequestIn", "PlanSummary"]

PlannerName = Literal["msf-mtpo", "astar", "bidir-astar", "astar-greedy"]


class PlanParams(BaseModel):
    """Overrides of the planner's stages (``planners.PipelineParams``); each is checked there too."""

    model_config = ConfigDict(extra="forbid", strict=True)

    neighbourhood: Literal[26, 98] | None = None
    prune: Literal["dp", "greedy", "none"] | None = None
    smooth: bool | None = None
    refine_grid: bool | None = None
    max_expansions: int | None = Field(default=None, ge=1, le=50_000_000)

    def overrides(self) -> dict[str, Any]:
        return self.model_dump(exclude_none=True)


class PlanRequestIn(BaseModel):
    """What the route validates: the scenario stays a raw object for ``planners.load_scenario``."""

    model_config = ConfigDict(extra="forbid")

    scenario_id: str | None = Field(default=None, min_length=1, max_length=64)
    scenario: dict[str, Any] | None = None
    planner: PlannerName = "msf-mtpo"
    params: PlanParams = Field(default_factory=PlanParams)

    @model_validator(mode="after")
    def _one_scenario(self) -> PlanRequestIn:
        if (self.scenario_id is None) == (self.scenario is None):
            raise ValueError("give exactly one of scenario_id and scenario")
        return self


class PlanRequestDoc(BaseModel):
    """``POST /v1/plans``: a stored scenario by id, or a scenario inline (stored too); exactly one of them."""

    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"oneOf": [{"required": ["scenario_id"]}, {"required": ["scenario"]}]}
    )

    scenario_id: str | None = Field(default=None, min_length=1, max_length=64)
    scenario: ScenarioDoc | None = None
    planner: PlannerName = "msf-mtpo"
    params: PlanParams = Field(default_factory=PlanParams)


class PlanDoc(BaseModel):
    """``msf-plan/1`` plus ``id``, ``scenario_id`` and ``created_at``."""

    model_config = ConfigDict(extra="allow")

    id: str
    scenario_id: str
    created_at: str
    format: Literal["msf-plan/1"]
    planner: str
    status: str
    params: dict[str, Any]
    path_enu_m: list[list[float]]
    waypoints_enu_m: list[list[float]]
    stages: dict[str, list[list[float]]]
    metrics: dict[str, Any]
    timing_ms: dict[str, float]
    violations: list[str]


class PlanSummary(BaseModel):
    id: str
    scenario_id: str
    planner: str
    status: str
    length_m: float | None
    total_ms: float
    created_at: str


class PlanList(BaseModel):
    items: list[PlanSummary]
    next_cursor: str | None
