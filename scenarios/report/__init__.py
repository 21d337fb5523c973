"""Reports and studies: summaries with intervals, paired tests, plots, markdown, stored studies and their tables."""

from scenarios.report.report import *  # noqa: F403
