"""Import OptiTrack Motive CSV exports as demonstrations.

The thesis recorded its tasks with OptiTrack (§5.2, app. A): three rigid
bodies on the table for the task frames and a marker on the demonstrator's
hand, its centre translated to the cup centre / the bottle's spout / the
thumb-index point, one for the human's movement and one for the robot's.
This module reads such a take, exported from Motive as CSV (format 1.2x,
Rotation Type = Quaternion, header on), into a :class:`MocapTake` (the type the
C3D reader, :func:`scenarios.data.c3d.read_c3d`, returns too; ``MotiveTake`` is
its former name) and, without a task instance, into a
:class:`tpinfer.Demonstration`. Importing recordings that a task can replay
(with a mapping file, object start poses and events) is
:mod:`scenarios.data.importer` (``tpinfer-sim import``, docs/recordings.md).

File layout (the rows Motive writes)::

    Format Version,1.23,Take Name,...,Export Frame Rate,120.0,...,Rotation Type,Quaternion,Length Units,Millimeters,...
    <blank>
    ,Type,Rigid Body,Rigid Body,...,Marker,Marker,Marker
    ,Name,human,human,...,human_hand,human_hand,human_hand
    ,ID,1,1,...,<id>,<id>,<id>
    [,Parent,...]                               (some Motive 3 exports)
    ,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,...,Position,Position,Position
    Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,...,X,Y,Z
    0,0.000000,<values>
    ...

The label rows are found by their label (``Type``, ``Name``, ``ID``,
``Parent``, in the first or second cell), the field row is the one just above
the ``Frame`` row, so files with or without the leading empty cell and with
an optional ``Parent`` row read alike. Columns of other types (``Rigid Body
Marker``, ``Bone``, unlabeled markers) and fields (``Mean Marker Error``,
``Marker Quality``) are skipped. Empty cells are occlusions.

Column mapping (:class:`MocapMapping`, defaults in brackets):

* rigid body ``frames[name]`` -> task frame ``name`` (``human`` -> ``"human"``,
  ``robot`` -> ``"robot"``, ``object`` -> ``"object"``): its pose, averaged over
  the take (the frames are static), gives ``A`` (the rigid body's rotation,
  projected on a rotation about z when ``planar``) and ``b`` (its pivot);
* marker ``human_marker`` [``human_hand``] -> ``Demonstration.human`` over the
  span where it is tracked (its duration -> ``Demonstration.duration``);
* marker ``robot_marker`` [``robot_hand``] -> ``Demonstration.robot`` over its
  own tracked span (its duration -> ``meta["robot_duration"]``);
  both resampled to ``steps`` [200] normalised steps. Gaps up to
  ``max_gap_s`` [0.1 s] inside a span are interpolated linearly; a longer gap
  raises :class:`tpinfer.DataFileError`.

Units and axes: ``Length Units`` (Meters, Centimeters, Millimeters) are
converted to metres. Motive's global frame is right-handed with Y up; the
testbed's is Z up: a point ``(X, Y, Z)`` becomes ``(X, -Z, Y)``, a rotation
``R`` becomes ``M R M^T`` with ``M = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]``
(det +1, so frames stay rotations). Exports already set to Z up pass
``up="z"``. ``MocapMapping.world`` (a :class:`tpinfer.Frame`) then maps the
converted coordinates to the testbed's world (origin on the floor under the
table centre); the thesis' calibration put the origin on the floor at half
the table's width, to the right of the demonstrator.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tpinfer import DEFAULT_STEPS, DataFileError, Demonstration, Frame, ParameterError, TPInferError, resample

#: Motive Y-up -> testbed Z-up: ``p_z_up = M @ p_y_up``.
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: Length units of the header and their factor to metres.
UNITS = {"meters": 1.0, "centimeters": 0.01, "millimeters": 0.001}
_LABELS = ("type", "name", "id", "parent")


@dataclass
class MocapTake:
    """A motion-capture take (Motive CSV or C3D) in testbed axes (Z up) and metres.

    Attributes:
        info: the header's ``key: value`` pairs (Motive: ``Take Name``, ``Export Frame Rate``...;
            C3D: ``format``, ``rate``, ``units``).
        times: (K,) sample times, in [s].
        rigid_bodies: ``{name: (pos (K, 3) [m], quat (K, 4) [w x y z])}``, NaN rows where occluded.
        markers: ``{name: (K, 3) [m]}``, NaN rows where occluded.
    """

    info: dict[str, str]
    times: np.ndarray
    rigid_bodies: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    markers: dict[str, np.ndarray] = field(default_factory=dict)


#: The former name of :class:`MocapTake` (a Motive take); kept for callers written before C3D import.
MotiveTake = MocapTake


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a quaternion ``[w x y z]`` (normalised first)."""
    return _quat_to_mat(q)


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[w x y z]`` of a 3x3 rotation matrix."""
    return _mat_to_quat(R)


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _mat_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion [w x y z] of a rotation matrix (Shepperd's method)."""
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        v = np.zeros(3)
        v[i] = 0.25 * s
        v[j] = (R[j, i] + R[i, j]) / s
        v[k] = (R[k, i] + R[i, k]) / s
        q = [(R[k, j] - R[j, k]) / s, *v]
    q = np.asarray(q)
    return q / np.linalg.norm(q)


def _number(cell: str, where: str) -> float:
    cell = cell.strip()
    if cell == "":
        return np.nan
    try:
        return float(cell)
    except ValueError:
        raise DataFileError(f"{where}: {cell!r} is not a number") from None


def read_motive_csv(path: str | Path, *, up: str = "y") -> MocapTake:
    """Read a Motive CSV export (layout in the module docstring) into testbed axes and metres.

    Args:
        path: the CSV file.
        up: the export's up axis, ``"y"`` (Motive's default) or ``"z"``.

    Raises:
        DataFileError: not a Motive CSV, an unsupported rotation type or unit,
            a missing header row, a non-numeric cell.
    """
    path = Path(path)
    if up not in ("y", "z"):
        raise DataFileError(f"read_motive_csv: up must be 'y' or 'z', got {up!r}")
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{str(path)!r}: cannot read ({exc})") from None
    where = str(path)
    if not rows or not rows[0] or rows[0][0].strip() != "Format Version":
        raise DataFileError(f"{where!r}: not a Motive CSV export (the first cell must be 'Format Version'); "
                            "export the take from Motive with the header enabled")
    first = rows[0]
    info = {first[i].strip(): first[i + 1].strip() for i in range(0, len(first) - 1, 2) if first[i].strip()}
    if info.get("Rotation Type", "Quaternion") != "Quaternion":
        raise DataFileError(f"{where!r}: Rotation Type is {info['Rotation Type']!r}; export with Rotation Type "
                            "= Quaternion")
    unit = info.get("Length Units", "Meters").lower()
    if unit not in UNITS:
        raise DataFileError(f"{where!r}: unknown Length Units {info['Length Units']!r}; use one of "
                            f"{', '.join(u.title() for u in UNITS)}")
    scale = UNITS[unit]
    try:
        i_frame = next(i for i, r in enumerate(rows) if r and r[0].strip() == "Frame")
    except StopIteration:
        raise DataFileError(f"{where!r}: no 'Frame,Time' header row; is this a Motive CSV with its header?") from None
    labels: dict[str, list[str]] = {}
    for r in rows[1:i_frame]:
        key = next((c.strip().lower() for c in r[:2] if c.strip()), "")
        if key in _LABELS:
            labels[key] = [c.strip() for c in r[2:]]
    if "type" not in labels or "name" not in labels:
        raise DataFileError(f"{where!r}: the header lacks its Type or Name row")
    fields = [c.strip() for c in rows[i_frame - 1][2:]]
    axes = [c.strip().upper() for c in rows[i_frame][2:]]
    data = [r for r in rows[i_frame + 1:] if r and any(c.strip() for c in r)]
    if not data:
        raise DataFileError(f"{where!r}: no data rows after the header")
    n_col = len(axes)
    cells = np.array([[_number(c, f"{where!r} row {i_frame + 2 + j}") for c in (r + [""] * n_col)[: n_col + 2]]
                      for j, r in enumerate(data)])
    times = cells[:, 1]
    if not np.isfinite(times).all() or np.any(np.diff(times) <= 0):
        raise DataFileError(f"{where!r}: the Time column must hold increasing numbers")
    vals = cells[:, 2:]
    M = Y_UP_TO_Z_UP if up == "y" else np.eye(3)

    cols: dict[tuple[str, str, str], dict[str, int]] = {}
    for c in range(n_col):
        typ = labels["type"][c] if c < len(labels["type"]) else ""
        name = labels["name"][c] if c < len(labels["name"]) else ""
        fld = fields[c] if c < len(fields) else ""
        if typ in ("Rigid Body", "Marker") and fld in ("Rotation", "Position") and axes[c] in ("X", "Y", "Z", "W"):
            cols.setdefault((typ, name, fld), {})[axes[c]] = c

    take = MocapTake(info=info, times=times)
    for (typ, name, fld), ax in cols.items():
        if fld != "Position":
            continue
        if set(ax) != {"X", "Y", "Z"}:
            raise DataFileError(f"{where!r}: {typ} {name!r} lacks a Position X, Y or Z column")
        pos = vals[:, [ax["X"], ax["Y"], ax["Z"]]] * scale @ M.T
        if typ == "Marker":
            take.markers[name] = pos
            continue
        rot = cols.get((typ, name, "Rotation"))
        if rot is None or set(rot) != {"X", "Y", "Z", "W"}:
            raise DataFileError(f"{where!r}: rigid body {name!r} lacks its Rotation X, Y, Z, W columns")
        q = vals[:, [rot["W"], rot["X"], rot["Y"], rot["Z"]]]
        quat = np.full_like(q, np.nan)
        for k in np.flatnonzero(np.isfinite(q).all(axis=1) & (np.linalg.norm(q, axis=1) > 1e-9)):
            quat[k] = _mat_to_quat(M @ _quat_to_mat(q[k]) @ M.T)
        pos[~np.isfinite(quat).all(axis=1)] = np.nan
        take.rigid_bodies[name] = (pos, quat)
    return take


@dataclass(frozen=True)
class MocapMapping:
    """Which columns of a take become which part of a demonstration (see the module docstring).

    Args:
        frames: ``{frame name: rigid body name}``.
        human_marker: marker of the human's recorded point.
        robot_marker: marker of the robot's recorded point (the demonstrator's
            hand playing the robot).
        world: maps the converted (Z-up, metre) coordinates to the testbed
            world; identity when None.
        planar: project each frame's rotation on a rotation about z (the
            table frames of the thesis; the tasks' methods need rotations).
        steps: normalised steps of the result.
        max_gap_s: longest occlusion interpolated inside a marker's span, in [s].
    """

    frames: Mapping[str, str] = field(default_factory=lambda: {"human": "human", "robot": "robot",
                                                                "object": "object"})
    human_marker: str = "human_hand"
    robot_marker: str = "robot_hand"
    world: Frame | None = None
    planar: bool = True
    steps: int = DEFAULT_STEPS
    max_gap_s: float = 0.1

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_gap_s) and self.max_gap_s >= 0):  # a NaN would interpolate every gap
            raise ParameterError(f"MocapMapping.max_gap_s must be a finite time >= 0 in [s], got {self.max_gap_s!r}")


def tracked_span(times: np.ndarray, x: np.ndarray, name: str, max_gap: float, where: str, *,
                 fix: str = "fill the gap in Motive first or raise max_gap_s") -> tuple[np.ndarray, np.ndarray]:
    """The tracked span of a marker, its gaps up to ``max_gap`` [s] interpolated linearly: (times, points).

    ``times`` (K,) [s], ``x`` (K, D) with NaN rows where occluded; the span runs
    from the first to the last tracked sample.

    Raises:
        DataFileError: fewer than 2 tracked samples, or a gap longer than
            ``max_gap`` (naming ``where``, the marker, the gap's time span and ``fix``).
    """
    ok = np.isfinite(x).all(axis=1)
    if ok.sum() < 2:
        raise DataFileError(f"{where}: marker {name!r} is tracked in fewer than 2 frames")
    i0, i1 = np.flatnonzero(ok)[[0, -1]]
    t, p, good = times[i0:i1 + 1], x[i0:i1 + 1].copy(), ok[i0:i1 + 1]
    if not good.all():
        edges = np.flatnonzero(np.diff(good.astype(int)))
        for a, b in zip(edges[::2], edges[1::2], strict=False):
            gap = t[b + 1] - t[a]
            if gap > max_gap:
                raise DataFileError(f"{where}: marker {name!r} is occluded for {gap:.3f} s, from t = {t[a]:.3f} s "
                                    f"to {t[b + 1]:.3f} s (more than max_gap_s = {max_gap} s); {fix}")
        for d in range(p.shape[1]):
            p[~good, d] = np.interp(t[~good], t[good], p[good, d])
    return t, p


def mean_frame(pos: np.ndarray, quat: np.ndarray, name: str, planar: bool, where: str) -> Frame:
    """A static rigid body's frame: mean pivot ``pos`` (K, 3) and mean rotation of ``quat`` (K, 4) [w x y z].

    Rows with NaN are skipped; ``planar`` keeps only the rotation about z (yaw).

    Raises:
        DataFileError: the rigid body is never tracked.
    """
    ok = np.isfinite(quat).all(axis=1) & np.isfinite(pos).all(axis=1)
    if not ok.any():
        raise DataFileError(f"{where}: rigid body {name!r} is never tracked")
    q = quat[ok]
    q = q * np.sign(q @ q[0])[:, None]  # one hemisphere
    R = _quat_to_mat(q.mean(axis=0))
    b = pos[ok].mean(axis=0)
    if planar:
        return Frame.from_yaw(float(np.arctan2(R[1, 0], R[0, 0])), b)
    return Frame(R, b)


def demonstration_from_take(take: MocapTake, mapping: MocapMapping | None = None, *,
                            gripper: Sequence[float] | None = None, meta: dict[str, Any] | None = None,
                            source: str = "take") -> Demonstration:
    """A demonstration from a take: frames from the rigid bodies, human and robot from the markers.

    Args:
        gripper: optional (steps,) gripper schedule of the robot part (mocap
            does not record it); zeros when omitted.
        meta: extra metadata (e.g. ``task``, ``position``, ``demo``, the objects of
            the scene); ``robot_duration`` and ``source`` are filled in.

    Raises:
        DataFileError: a mapped rigid body or marker is missing or badly occluded.
    """
    m = mapping or MocapMapping()
    where = repr(source)
    world = m.world or Frame.identity(3)
    frames = {}
    for fname, body in m.frames.items():
        if body not in take.rigid_bodies:
            raise DataFileError(f"{where}: no rigid body {body!r} for frame {fname!r}; the take has "
                                f"{sorted(take.rigid_bodies) or 'none'} (set MocapMapping.frames)")
        fr = mean_frame(*take.rigid_bodies[body], body, m.planar, where)
        frames[fname] = world.compose(fr)
    parts = {}
    for role, marker in (("human", m.human_marker), ("robot", m.robot_marker)):
        if marker not in take.markers:
            raise DataFileError(f"{where}: no marker {marker!r} for the {role}; the take has "
                                f"{sorted(take.markers) or 'none'} (set MocapMapping.{role}_marker)")
        t, p = tracked_span(take.times, take.markers[marker], marker, m.max_gap_s, where)
        parts[role] = (float(t[-1] - t[0]), resample(world.apply(p), m.steps))
    out_meta = dict(meta or {})
    out_meta.update(robot_duration=parts["robot"][0], source=str(source))
    try:
        return Demonstration(parts["human"][1], parts["robot"][1], frames,
                             None if gripper is None else np.asarray(gripper, dtype=np.float64),
                             parts["human"][0], out_meta)
    except TPInferError as exc:
        raise DataFileError(f"{where}: {exc}") from None


def load_motive_demos(paths: Iterable[str | Path], mapping: MocapMapping | None = None, *, up: str = "y",
                      meta: dict[str, Any] | None = None) -> list[Demonstration]:
    """One demonstration per Motive CSV file (numbered ``demo`` 1.. in the given order)."""
    out = []
    for k, p in enumerate(paths, start=1):
        info = {"demo": k, **(meta or {})}
        out.append(demonstration_from_take(read_motive_csv(p, up=up), mapping, meta=info, source=str(p)))
    if not out:
        raise DataFileError("load_motive_demos: no files given")
    return out


def write_motive_csv(path: str | Path, times: np.ndarray, rigid_bodies: Mapping[str, tuple[np.ndarray, np.ndarray]],
                     markers: Mapping[str, np.ndarray], *, units: str = "Millimeters", take_name: str = "take",
                     up: str = "y", decimals: int = 6) -> Path:
    """Write a take in the Motive CSV layout above (for fixtures and converters).

    Inputs are in testbed axes (Z up) and metres: ``rigid_bodies`` ``{name:
    (pos (K, 3), quat (K, 4) [w x y z])}``, ``markers`` ``{name: (K, 3)}``; NaN
    rows are written as empty cells (occlusions). Positions are written with
    ``decimals`` digits after the point (in ``units``), rotations with 6.
    """
    if units.lower() not in UNITS:
        raise DataFileError(f"write_motive_csv: unknown units {units!r}")
    s = 1.0 / UNITS[units.lower()]
    Minv = Y_UP_TO_Z_UP.T if up == "y" else np.eye(3)
    rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else 120.0
    head = ["Format Version", "1.23", "Take Name", take_name, "Capture Frame Rate", f"{rate:.6f}",
            "Export Frame Rate", f"{rate:.6f}", "Total Exported Frames", str(len(times)), "Rotation Type",
            "Quaternion", "Length Units", units, "Coordinate Space", "Global"]
    header: list[tuple[str, str, str, str, str]] = []  # (type, name, id, field, axis) per column
    columns: list[np.ndarray] = []

    def add(typ: str, name: str, ident: str, fld: str, axis: str, col: np.ndarray) -> None:
        header.append((typ, name, ident, fld, axis))
        columns.append(col)

    for i, (name, (pos, quat)) in enumerate(rigid_bodies.items(), start=1):
        q_motive = np.full((len(times), 4), np.nan)
        for k in range(len(times)):
            if np.isfinite(quat[k]).all():
                q_motive[k] = _mat_to_quat(Minv @ _quat_to_mat(np.asarray(quat[k])) @ Minv.T)
        p_motive = np.asarray(pos) @ Minv.T * s
        for ax, c in zip("XYZW", (1, 2, 3, 0), strict=True):
            add("Rigid Body", name, str(i), "Rotation", ax, q_motive[:, c])
        for d, ax in enumerate("XYZ"):
            add("Rigid Body", name, str(i), "Position", ax, p_motive[:, d])
        add("Rigid Body", name, str(i), "Mean Marker Error", "", np.full(len(times), 0.0001))
    for j, (name, pts) in enumerate(markers.items(), start=1):
        p_motive = np.asarray(pts) @ Minv.T * s
        for d, ax in enumerate("XYZ"):
            add("Marker", name, f"{j:X}", "Position", ax, p_motive[:, d])
    types, names, ids, flds, axes = (list(c) for c in zip(*header, strict=True))
    digits = [decimals if f == "Position" else 6 for f in flds]
    path = Path(path)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        w.writerow([])
        w.writerow(["", "Type", *types])
        w.writerow(["", "Name", *names])
        w.writerow(["", "ID", *ids])
        w.writerow(["", "", *flds])
        w.writerow(["Frame", "Time (Seconds)", *axes])
        for k, t in enumerate(times):
            w.writerow([str(k), f"{t:.6f}", *("" if not np.isfinite(c[k]) else f"{c[k]:.{n}f}"
                                                for c, n in zip(columns, digits, strict=True))])
    return path


__all__ = ["Y_UP_TO_Z_UP", "UNITS", "MocapMapping", "MocapTake", "MotiveTake", "mat_to_quat", "mean_frame",
           "quat_to_mat", "tracked_span", "demonstration_from_take", "load_motive_demos", "read_motive_csv",
           "write_motive_csv"]
