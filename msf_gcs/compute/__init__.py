"""Compute: where heavy work runs, behind one ``concurrent.futures.Executor`` seam: the service's planning pool,
and ``make_executor`` (a local spawn pool or a Dask cluster) for batch work such as ``msf-gcs compare``."""

from msf_gcs.compute.executors import make_executor
from msf_gcs.compute.pool import PlanJob, PlanningPool, PlanOutcome, PoolBusy, PoolTimeout, process_executor

__all__ = ["PlanJob", "PlanOutcome", "PlanningPool", "PoolBusy", "PoolTimeout", "make_executor", "process_executor"]
