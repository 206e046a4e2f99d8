"""The seeded avoidance benchmark suite: tiers, static worlds, intercept placement, episodes, the suite folder.

``generate_episode(seed, index, maps)`` is a pure function of its arguments; ``SuiteFolder`` and
``generate_suite`` write a suite to disk (``msf-gcs scenarios generate``); ``load_manifest`` reads it back.
"""

from msf_gcs.suite.episode import DEPART_S, Episode, callsign, generate_episode, nominal_clearance
from msf_gcs.suite.placement import Nominal
from msf_gcs.suite.runner import generate_suite, read_maps
from msf_gcs.suite.store import SuiteFolder, SuiteFolderError, build_manifest, load_manifest
from msf_gcs.suite.tiers import TIERS, Tier, tier_counts, tier_of

__all__ = [
    "DEPART_S",
    "TIERS",
    "Episode",
    "Nominal",
    "SuiteFolder",
    "SuiteFolderError",
    "Tier",
    "build_manifest",
    "callsign",
    "generate_episode",
    "generate_suite",
    "load_manifest",
    "nominal_clearance",
    "read_maps",
    "tier_counts",
    "tier_of",
]
