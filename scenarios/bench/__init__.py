"""Benchmarks: speed figures of the methods and the simulator (``tpinfer-sim bench``)."""

from scenarios.bench.run import *  # noqa: F403
