"""msf-gcs: the ground-control service around the MSF-MTPO planner."""

__version__ = "0.1.0"
__all__ = ["__version__"]
