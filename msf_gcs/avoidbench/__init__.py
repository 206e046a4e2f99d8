"""The avoidance benchmark: every episode of a suite flown by every avoider in the lockstep harness.

``run_episode`` (``episode``) flies one and judges it from the truth; ``run_bench`` (``runner``) runs a suite with
worker processes into a resumable folder; ``summarise``/``markdown`` (``report``) make the tables; ``plot_runs``
(``pictures``) draws flown tracks.
"""

from msf_gcs.avoidbench.episode import EpisodeRun, Truth, run_episode, total_steering_deg
from msf_gcs.avoidbench.pictures import plot_runs
from msf_gcs.avoidbench.report import markdown, summarise
from msf_gcs.avoidbench.runner import BenchFolderError, run_bench

__all__ = [
    "BenchFolderError",
    "EpisodeRun",
    "Truth",
    "markdown",
    "plot_runs",
    "run_bench",
    "run_episode",
    "summarise",
    "total_steering_deg",
]
