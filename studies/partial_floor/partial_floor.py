"""What a TP partial-observation prediction costs besides its global yaw search (under ``tp_partial_predict_ms``).

    python studies/partial_floor/partial_floor.py [--calls 300]

The bench's partial call (``scenarios.bench.methods``' data: 9 demonstrations, T = 200, the first
70 % of the test movement, phase estimated, tp-planar as registered) is timed (median of 9 x 50
calls), then profiled (cProfile, ``--calls`` calls): printed are the median [ms], the share of
the profiled time spent in the planar yaw search (``tpinfer.tp_partial``'s ``_yaw_search``, found
by name in the profile) and the time the rest would take at that share, the floor a faster search
could reach. The profiler inflates small calls, so the share is an estimate.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import timeit

import numpy as np
from threadpoolctl import threadpool_limits

from scenarios.bench.methods import frame_demos
from tpinfer import TPInference


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=300)
    args = ap.parse_args()
    demos = frame_demos(np.random.default_rng(1), n=10)
    train, test = demos[:9], demos[9]
    known = {k: test.frames[k] for k in ("human", "robot")}
    with threadpool_limits(limits=1):
        model = TPInference(planar_axis="z", reg="auto").fit(train)
        prefix = test.human[:140]

        def call():
            return model.predict(prefix, known_frames=known, phase="auto")
        median = statistics.median(timeit.timeit(call, number=50) * 20.0 for _ in range(9))
        prof = cProfile.Profile()
        prof.enable()
        for _ in range(args.calls):
            call()
        prof.disable()
    stats = pstats.Stats(prof).stats
    cum = {f"{fn[0].rsplit('/', 1)[-1]}:{fn[2]}": v[3] for fn, v in stats.items()}
    share = cum["tp_partial.py:_yaw_search"] / cum["tp_inference.py:predict"]
    print(f"tp-planar partial predict {median:.2f} ms; the yaw search {share:.2f} of the profiled time; "
          f"the rest at that share {median * (1.0 - share):.2f} ms")


if __name__ == "__main__":
    main()
