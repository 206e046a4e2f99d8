"""The browser view: an interactive 3-D page per plan and per flight (plotly.js from the ``plotly`` package's own
file, so it works with no internet). ``figure`` builds the plotly figure; ``static/`` holds the page script."""

from msf_gcs.web.figure import flight_figure, plan_figure

__all__ = ["flight_figure", "plan_figure"]
