"""C3D motion-capture files (markers only) as :class:`scenarios.data.motive.MocapTake`, through the ``c3d`` library.

A C3D file holds 3-D points (markers) per frame, labelled in ``POINT:LABELS``,
sampled at ``POINT:RATE`` [Hz], in ``POINT:UNITS`` (``mm``, ``cm`` or ``m``).
Each point of a frame carries a residual; a residual < 0 is the C3D flag of an
invalid (occluded) sample, which becomes a NaN row here (a gap). Some writers
mark an occluded sample by writing it as exactly (0, 0, 0) without the flag: a
sample at exactly (0, 0, 0) is a gap too (a real marker is never recorded
exactly at the mocap origin; with 16-bit points, within half ``POINT:SCALE``
of it on all three axes). Times run from 0 at the file's first frame:
``t = (frame - first_frame) / rate`` [s].

Axes: ``up = "y"`` (the Motive/OptiTrack default) converts ``(X, Y, Z)`` to the
testbed's Z-up ``(X, -Z, Y)`` (:data:`scenarios.data.motive.Y_UP_TO_Z_UP`); ``up = "z"``
keeps them. C3D has no rigid bodies: a frame or an object orientation comes
from three markers (see :mod:`scenarios.data.take`).

:func:`write_c3d` writes such a file (fixtures, converters), with the
library's writer.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path

import c3d
import numpy as np

from scenarios.data.motive import Y_UP_TO_Z_UP, MocapTake
from tpinfer import DataFileError

#: ``POINT:UNITS`` spellings and their factor to metres.
C3D_UNITS = {"mm": 0.001, "millimeters": 0.001, "cm": 0.01, "centimeters": 0.01, "m": 1.0, "meters": 1.0}


def _axes(up: str, who: str) -> np.ndarray:
    if up not in ("y", "z"):
        raise DataFileError(f"{who}: up must be 'y' or 'z', got {up!r}")
    return Y_UP_TO_Z_UP if up == "y" else np.eye(3)


def _scale(units: str, where: str) -> float:
    key = units.strip().lower()
    if key not in C3D_UNITS:
        raise DataFileError(f"{where!r}: unknown point units {units!r}; give units = \"mm\", \"cm\" or \"m\" "
                            "in the mapping")
    return C3D_UNITS[key]


def _read_points(path: Path) -> tuple[dict[str, str], list[str], np.ndarray]:
    """(info, labels, points (K, P, 4): x, y, z in file units and the residual) of a C3D file."""
    where = str(path)
    try:
        with path.open("rb") as fh, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reader = c3d.Reader(fh)
            labels = [str(lab).strip() for lab in reader.point_labels]
            frames = [pts[:, :4].astype(np.float64) for _, pts, _ in reader.read_frames()]
            units = reader.get("POINT:UNITS")
            info = {"format": "C3D", "rate": f"{float(reader.point_rate):g}",
                    "units": "" if units is None else units.string_value.strip(),
                    "point_units": "" if units is None else units.string_value.strip(),
                    "first_frame": str(int(reader.first_frame))}
    except OSError as exc:
        raise DataFileError(f"{where!r}: cannot read ({exc.strerror or exc})") from None
    except Exception as exc:  # the library raises ValueError, struct.error, AttributeError... on a bad file
        raise DataFileError(f"{where!r}: not a readable C3D file ({type(exc).__name__}: {exc}); "
                            "export the take as C3D (or give a Motive CSV, .csv)") from None
    if not frames:
        raise DataFileError(f"{where!r}: the C3D file holds no frames")
    points = np.stack(frames)
    if points.shape[1] != len(labels):
        raise DataFileError(f"{where!r}: {points.shape[1]} points per frame but {len(labels)} POINT:LABELS")
    return info, labels, points


def read_c3d(path: str | Path, *, up: str = "y", units: str | None = None) -> MocapTake:
    """Read a C3D file's labelled points into a :class:`~scenarios.data.motive.MocapTake` (markers only).

    Args:
        path: the ``.c3d`` file.
        up: the file's up axis, ``"y"`` or ``"z"``.
        units: ``"mm"``, ``"cm"`` or ``"m"``, overriding ``POINT:UNITS`` (which is used when None).

    Returns:
        The take: ``times`` (K,) [s] from the first frame, ``markers`` ``{label: (K, 3)}`` in [m],
        testbed axes, NaN rows where the residual is < 0 or the point is exactly (0, 0, 0) (occluded).

    Raises:
        DataFileError: not a C3D file, unknown units, a rate <= 0, duplicate or empty labels.
    """
    path = Path(path)
    M = _axes(up, "read_c3d")
    info, labels, points = _read_points(path)
    where = str(path)
    rate = float(info["rate"])
    if not (np.isfinite(rate) and rate > 0):
        raise DataFileError(f"{where!r}: POINT:RATE is {rate}; the file needs a positive frame rate")
    unit = units if units is not None else info["units"]
    if not unit:
        raise DataFileError(f"{where!r}: the file has no POINT:UNITS; give units = \"mm\" (or cm, m) in the mapping")
    scale = _scale(unit, where)
    dup = sorted({lab for lab in labels if labels.count(lab) > 1 or not lab})
    if dup:
        raise DataFileError(f"{where!r}: point labels must be unique and non-empty, got duplicates {dup}; "
                            "relabel the markers")
    info["units"] = unit  # as read; the file's own POINT:UNITS stay in info["point_units"]
    times = np.arange(points.shape[0], dtype=np.float64) / rate
    take = MocapTake(info=info, times=times)
    for j, lab in enumerate(labels):
        xyz = points[:, j, :3] * scale @ M.T
        xyz[(points[:, j, 3] < 0) | np.all(points[:, j, :3] == 0.0, axis=1)] = np.nan  # gaps (module docstring)
        take.markers[lab] = xyz
    return take


def write_c3d(path: str | Path, times: np.ndarray, markers: Mapping[str, np.ndarray], *, units: str = "mm",
              up: str = "y", resolution: float | None = None) -> Path:
    """Write markers to a C3D file (for fixtures and converters); returns the path.

    Args:
        times: (K,) uniformly spaced sample times, in [s] (the rate is their inverse spacing).
        markers: ``{label: (K, 3)}`` in testbed axes (Z up) and metres; NaN rows are written
            as invalid samples (residual -1).
        units: ``POINT:UNITS`` of the file (``"mm"``, ``"cm"``, ``"m"``).
        up: the file's up axis.
        resolution: None writes float32 points; a number [file units] writes 16-bit integer
            points with that scale (``POINT:SCALE``), half the size.
    """
    times = np.asarray(times, dtype=np.float64)
    if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
        raise DataFileError("write_c3d: times must be (K,) increasing, K >= 2")
    rate = (times.size - 1) / (times[-1] - times[0])
    s = 1.0 / _scale(units, "write_c3d")
    Minv = _axes(up, "write_c3d").T
    labels = list(markers)
    frames = np.zeros((times.size, len(labels), 5), dtype=np.float32)
    for j, lab in enumerate(labels):
        xyz = np.asarray(markers[lab], dtype=np.float64) @ Minv.T * s
        bad = ~np.isfinite(xyz).all(axis=1)
        if resolution is not None:  # the library truncates x / resolution towards 0: round to nearest instead
            xyz = xyz + 0.5 * resolution * np.sign(xyz)
        frames[:, j, :3] = np.where(bad[:, None], 0.0, xyz)
        frames[:, j, 3] = np.where(bad, -1.0, 0.0 if resolution is None else resolution)
    writer = c3d.Writer(point_rate=float(rate), point_scale=-1.0 if resolution is None else float(resolution),
                        point_units=f"{units:<4}")
    writer.set_point_labels(labels)
    empty = np.zeros((0, 0), dtype=np.float32)
    writer.add_frames([(frames[k], empty) for k in range(times.size)])
    path = Path(path)
    with path.open("wb") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No analog data found": none is written
        writer.write(fh)
    return path


__all__ = ["C3D_UNITS", "read_c3d", "write_c3d"]
