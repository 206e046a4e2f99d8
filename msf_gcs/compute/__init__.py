"""Compute for the service: the planning pool behind a ``concurrent.futures.Executor`` seam."""

from msf_gcs.compute.pool import PlanJob, PlanningPool, PlanOutcome, PoolBusy, PoolTimeout, process_executor

__all__ = ["PlanJob", "PlanOutcome", "PlanningPool", "PoolBusy", "PoolTimeout", "process_executor"]
