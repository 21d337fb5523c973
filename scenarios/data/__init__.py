"""Data files and motion-capture import: the npz demonstration file, ``--data`` sources, Motive CSV and C3D takes.

Modules (each imports only modules above it in this list):

* :mod:`scenarios.data.npz`: the npz demonstration file (``save_demos``, ``load_demos``, ``read_npz``);
* :mod:`scenarios.data.source`: the ``--data`` source of an evaluation (a file or a folder of them);
* :mod:`scenarios.data.motive`: Motive CSV exports, the :class:`MocapTake` every reader returns;
* :mod:`scenarios.data.c3d`: C3D files (markers only);
* :mod:`scenarios.data.mapping`: the mapping file (which marker or rigid body is what);
* :mod:`scenarios.data.take`: tracks, recordings, what a task takes from one, cutting a take;
* :mod:`scenarios.data.events`: the event rule (lift-off, grasp, release, pen down) and its checks;
* :mod:`scenarios.data.importer`: recordings to demonstrations, the checks at the door, ``tpinfer-sim import``.
"""

from scenarios.data.c3d import read_c3d, write_c3d
from scenarios.data.events import (
    LEAVE_DIST_M,
    MOVE_SPEED,
    REST_DWELL_S,
    REST_SPEED,
    TOUCH_M,
    EventDetectionError,
    attach_events,
    check_durations,
    event_fractions,
    lift_off,
    rest_for_good,
    rest_middle,
    rest_start_before,
    tilt_angles,
    touch_down,
)
from scenarios.data.importer import (
    build_recording,
    check_take_file,
    demonstration_from_recording,
    import_recordings,
    read_take,
)
from scenarios.data.mapping import (
    DemoEntry,
    MappingError,
    ObjectMap,
    PoseSource,
    RecordingMapping,
    load_mapping,
    mapping_from_dict,
)
from scenarios.data.motive import MocapTake, read_motive_csv, write_motive_csv
from scenarios.data.npz import load_demos, read_npz, save_demos
from scenarios.data.take import (
    SPEED_WINDOW_S,
    TABLE_SNAP_M,
    RecordedObject,
    Recording,
    RecordingError,
    RecordingSpec,
    Track,
    cut_recording,
    frame_from_markers,
)

__all__ = [
    "DemoEntry", "EventDetectionError", "LEAVE_DIST_M", "MOVE_SPEED", "MappingError", "MocapTake", "ObjectMap",
    "PoseSource", "REST_DWELL_S", "REST_SPEED", "RecordedObject", "Recording", "RecordingError",
    "RecordingMapping", "RecordingSpec", "SPEED_WINDOW_S", "TABLE_SNAP_M", "TOUCH_M", "Track", "attach_events",
    "build_recording", "check_durations", "check_take_file", "cut_recording", "demonstration_from_recording",
    "event_fractions", "frame_from_markers", "import_recordings", "lift_off", "load_demos", "load_mapping",
    "mapping_from_dict", "read_c3d", "read_motive_csv", "read_npz", "read_take", "rest_for_good", "rest_middle",
    "rest_start_before", "save_demos", "tilt_angles", "touch_down", "write_c3d", "write_motive_csv",
]
