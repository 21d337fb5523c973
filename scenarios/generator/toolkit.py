"""The demonstration generator, one import for the task files (``from scenarios import demos as D``).

The thesis recorded its demonstrations with OptiTrack (ch. 5, app. A); they are
not public, so the tasks generate demonstrations with the same structure and
the same difficulties. The machinery lives in one module per concern; this
module gathers their names:

* :mod:`scenarios.setups`: table layouts (positions), object geometry, placements.
* :mod:`scenarios.feasibility`: reach, table-edge and clearance checks (:class:`UnreachableSetupError`).
* :mod:`scenarios.paths`: minimum-jerk paths through via-points, polylines, chains.
* :mod:`scenarios.recording`: the human variability, mocap sampling, gripper schedules, the validity shift.

Executing a trajectory in a demonstration's scene is :func:`scenarios.episode.execute_trajectory`
(still importable from here).
"""

from __future__ import annotations

from scenarios.generator.paths import (  # noqa: F401
    ChainPath,
    MinJerkPath,
    PolylinePath,
    Via,
    bulge_point,
)
from scenarios.generator.variability import (  # noqa: F401
    MOCAP_RATE,
    Style,
    Variability,
    carried,
    draw_timing,
    gripper_schedule,
    human_path,
    merge_events,
    record,
    record_robot,
    robot_path,
    shift_robot,
    smooth_window,
    step_of,
)
from scenarios.layout.feasibility import (  # noqa: F401
    HUMAN_REACH,
    REACH_PATH,
    REACH_SHOULDER,
    REACH_TARGET,
    REACH_TOP,
    UnreachableSetupError,
    check_clearance,
    check_human_reach,
    check_on_table,
    check_reach,
)
from scenarios.layout.setups import (  # noqa: F401
    BOTTLE_HEIGHT,
    CUP,
    DEFAULT_SETUPS,
    GRASP_BELOW_TOP,
    HOME_PINCH,
    PAPER_SIZE,
    PAPER_THICKNESS,
    PEN_REACH,
    TABLE_SIZE,
    TABLE_Z,
    TAPERED_CUP,
    CupGeometry,
    Placement,
    Setup,
    held_offset,
    placements,
    robot_neutral,
    start_spot,
)

