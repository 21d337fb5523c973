"""Demonstrations as npz data files (the schema of DESIGN.md), and the demos entry point.

Schema (``N`` demonstrations of ``T`` steps in ``D`` dimensions, ``F`` frames):

==================  ==============  =================================================
key                 shape / dtype   meaning
==================  ==============  =================================================
``human``           (N, T, D) f8    human trajectories, world [m]
``robot``           (N, T, D) f8    robot trajectories, world [m]
``gripper``         (N, T) f8       gripper command in [0, 1] (0 open, 1 closed)
``duration``        (N,) f8         real duration of the human movement [s]; NaN = unknown
``position``        (N,) i8         setup (position) number, 1-based (0: a user setup)
``demo``            (N,) i8         demonstration number in its position, 1-based
``frame_names``     (F,) str        frame names, the same for every demonstration
``frames_A``        (N, F, D, D) f8 frame matrices, ``x_world = A x_local + b``
``frames_b``        (N, F, D) f8    frame origins, world [m]
``meta_json``       (N,) str        each demonstration's ``meta`` as JSON, its task
                                    instance left out (optional)
``instance_json``   (N,) str        each demonstration's task instance
                                    (:meth:`scenarios.layout.instance.TaskInstance.to_dict`,
                                    schema ``tpinfer-instance/1``; "" for none; optional)
``format``          () str          ``"tpinfer-demos/2"`` (optional)
==================  ==============  =================================================

Format ``tpinfer-demos/1`` (before the task instance) stored the instance's
fields as keys of ``meta_json``; such files still load, and
:func:`scenarios.layout.instance.instance_of` converts their meta when a task
replays them.

DESIGN.md fixes T = 200 and D = 3 for the simulator's files; the loader accepts
any consistent T >= 2 and D in {2, 3} (recorded 2-D data sets exist).
Files are written without pickles and read with ``allow_pickle=False``: a
pickled, corrupt, truncated or incomplete file raises
:class:`tpinfer.DataFileError` naming what is wrong, never runs code.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.layout.instance import InstanceError, TaskInstance
from tpinfer import DataFileError, Demonstration, Frame, TPInferError

#: Value of the optional ``format`` entry written by :func:`save_demos`.
FORMAT = "tpinfer-demos/2"
#: Formats :func:`load_demos` reads.
FORMATS = ("tpinfer-demos/1", FORMAT)
#: Keys every demonstration file must hold.
REQUIRED_KEYS = ("human", "robot", "gripper", "duration", "position", "demo", "frame_names", "frames_A",
                 "frames_b")


def _jsonable(x: Any) -> Any:
    """``x`` with numpy scalars/arrays turned into plain Python (for meta)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def save_demos(path: str | Path, demos: Sequence[Demonstration]) -> Path:
    """Write demonstrations to ``path`` (an npz, compressed, no pickles); returns the path.

    All demonstrations must share T, D and the set of frame names. ``meta`` is
    stored as JSON (entries that JSON cannot hold are refused).

    Raises:
        DataFileError: no demonstrations, mixed shapes or frame sets, meta that
            is not JSON-serialisable, or a path that cannot be written.
    """
    demos = list(demos)
    if not demos:
        raise DataFileError("save_demos: no demonstrations to write")
    for i, d in enumerate(demos):
        if not isinstance(d, Demonstration):
            raise DataFileError(f"save_demos: item {i} is a {type(d).__name__}, not a tpinfer.Demonstration")
    T, D = demos[0].steps, demos[0].dim
    names = list(demos[0].frames)
    metas, instances = [], []
    for i, d in enumerate(demos):
        if (d.steps, d.dim) != (T, D):
            raise DataFileError(f"save_demos: demonstration {i} is ({d.steps}, {d.dim}) but demonstration 0 is "
                                f"({T}, {D}); resample them to the same T first")
        if set(d.frames) != set(names):
            raise DataFileError(f"save_demos: demonstration {i} has frames {sorted(d.frames)} but demonstration 0 "
                                f"has {sorted(names)}; a file holds one frame set")
        meta = dict(d.meta)
        inst = meta.pop("instance", None)
        try:
            metas.append(json.dumps(_jsonable(meta), sort_keys=True, allow_nan=False))
            instances.append("" if inst is None else json.dumps(_instance_dict(inst, i), sort_keys=True,
                                                                  allow_nan=False))
        except (TypeError, ValueError) as exc:
            raise DataFileError(f"save_demos: meta of demonstration {i} is not JSON-serialisable ({exc})") from None
    arrays = {
        "human": np.stack([d.human for d in demos]),
        "robot": np.stack([d.robot for d in demos]),
        "gripper": np.stack([d.gripper for d in demos]),
        "duration": np.array([np.nan if d.duration is None else d.duration for d in demos], dtype=np.float64),
        "position": np.array([int(d.meta.get("position", 0)) for d in demos], dtype=np.int64),
        "demo": np.array([int(d.meta.get("demo", i + 1)) for i, d in enumerate(demos)], dtype=np.int64),
        "frame_names": np.array(names, dtype=str),
        "frames_A": np.stack([np.stack([d.frames[n].A for n in names]) for d in demos]),
        "frames_b": np.stack([np.stack([d.frames[n].b for n in names]) for d in demos]),
        "meta_json": np.array(metas, dtype=str),
        "instance_json": np.array(instances, dtype=str),
        "format": np.array(FORMAT),
    }
    path = Path(path)
    try:
        with path.open("wb") as fh:
            np.savez_compressed(fh, **arrays)
    except OSError as exc:
        raise DataFileError(f"save_demos: cannot write {str(path)!r} ({exc.strerror or exc})") from None
    return path


def _instance_dict(inst: Any, i: int) -> dict[str, Any]:
    if isinstance(inst, TaskInstance):
        return inst.to_dict()
    if isinstance(inst, dict):
        return inst
    raise DataFileError(f"save_demos: meta['instance'] of demonstration {i} is a {type(inst).__name__}, "
                        "not a scenarios.layout.instance.TaskInstance")


def _load_instance(z: dict[str, np.ndarray], i: int, where: str) -> Any:
    """The task instance of demonstration ``i`` of a file (None when the file stores none)."""
    if "instance_json" not in z:
        return None
    text = str(z["instance_json"][i])
    if not text:
        return None
    try:
        return TaskInstance.from_dict(json.loads(text))
    except json.JSONDecodeError as exc:
        raise DataFileError(f"{where!r}: instance_json[{i}] is not valid JSON ({exc})") from None
    except InstanceError as exc:
        raise DataFileError(f"{where!r}: demonstration {i}: {exc}") from None


def read_npz(path: str | Path, label: str | None = None, hint: str = "write it with scenarios.data.npz.save_demos"
             ) -> dict[str, np.ndarray]:
    """Every array of an npz file, read without pickles; a file that is not one is a one-line error.

    Args:
        path: the file.
        label: how messages name it (default the quoted path, e.g. ``"--trajectory 'x.npz'"``).
        hint: what to do instead, appended to a wrong-format message.

    Raises:
        DataFileError: no such file, not a zip archive (a text file, a renamed ``.npy``), pickled
            content, a corrupt or truncated archive.
    """
    path = Path(path)
    where = label or repr(str(path))
    if not path.is_file():
        raise DataFileError(f"{where}: no such file")
    try:
        with path.open("rb") as fh:
            magic = fh.read(6)
    except OSError as exc:
        raise DataFileError(f"{where}: cannot read ({exc.strerror or exc})") from None
    if not magic.startswith(b"PK"):
        what = "a single .npy array" if magic == b"\x93NUMPY" else "not a zip archive"
        raise DataFileError(f"{where}: not an npz file ({what}); {hint}")
    try:
        z = np.load(path, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise DataFileError(f"{where}: not an npz archive (a single .npy array?); {hint}")
        with z:
            return {k: z[k] for k in z.files}
    except DataFileError:
        raise
    except ValueError as exc:
        if "pickle" in str(exc).lower():
            raise DataFileError(f"{where}: holds pickled objects, which are refused (they could run "
                                "code); store plain numeric and string arrays only") from None
        raise DataFileError(f"{where}: not a readable npz file ({exc})") from None
    except (OSError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise DataFileError(f"{where}: corrupt or truncated npz file ({type(exc).__name__}: {exc})") from None


def load_demos(path: str | Path) -> list[Demonstration]:
    """Read demonstrations written by :func:`save_demos` (or any file of the schema).

    Raises:
        DataFileError: missing file, not an npz, pickled content, missing keys,
            inconsistent shapes, non-finite values, singular frames or bad meta.
    """
    path = Path(path)
    z = read_npz(path)
    where = str(path)
    missing = [k for k in REQUIRED_KEYS if k not in z]
    if missing:
        raise DataFileError(f"{where!r}: missing {', '.join(missing)} (has {', '.join(sorted(z)) or 'nothing'}); "
                            "see scenarios.data.npz for the schema")
    human, robot, gripper = z["human"], z["robot"], z["gripper"]
    for key in ("human", "robot", "gripper", "duration", "frames_A", "frames_b"):
        if not np.issubdtype(z[key].dtype, np.number):
            raise DataFileError(f"{where!r}: {key} must be numeric, got dtype {z[key].dtype}")
    if human.ndim != 3 or human.shape[2] not in (2, 3) or human.shape[1] < 2:
        raise DataFileError(f"{where!r}: human must be (N, T, D) with D in (2, 3), got {human.shape}")
    N, T, D = human.shape
    names = [str(n) for n in np.atleast_1d(z["frame_names"])]
    F = len(names)
    expect = {"robot": (N, T, D), "gripper": (N, T), "duration": (N,), "position": (N,), "demo": (N,),
              "frames_A": (N, F, D, D), "frames_b": (N, F, D)}
    for key, shape in expect.items():
        if z[key].shape != shape:
            raise DataFileError(f"{where!r}: {key} has shape {z[key].shape}, expected {shape} "
                                f"(N={N}, T={T}, D={D}, F={F})")
    if F == 0 or len(set(names)) != F:
        raise DataFileError(f"{where!r}: frame_names must be non-empty and unique, got {names}")
    for key in ("human", "robot", "gripper", "frames_A", "frames_b"):
        if not np.isfinite(z[key]).all():
            raise DataFileError(f"{where!r}: {key} holds NaN or inf values")
    for key in ("meta_json", "instance_json"):
        if key in z and z[key].shape != (N,):
            raise DataFileError(f"{where!r}: {key} has shape {z[key].shape}, expected ({N},)")
    fmt = str(z["format"]) if "format" in z else FORMAT
    if fmt not in FORMATS:
        raise DataFileError(f"{where!r}: format {fmt!r} is not one of {', '.join(FORMATS)}; "
                            "upgrade tpinfer-sim or rewrite the file with scenarios.data.npz.save_demos")
    out = []
    for i in range(N):
        meta: dict[str, Any] = {}
        if "meta_json" in z:
            try:
                meta = json.loads(str(z["meta_json"][i]))
            except json.JSONDecodeError as exc:
                raise DataFileError(f"{where!r}: meta_json[{i}] is not valid JSON ({exc})") from None
            if not isinstance(meta, dict):
                raise DataFileError(f"{where!r}: meta_json[{i}] must be a JSON object")
        meta["position"] = int(z["position"][i])
        meta["demo"] = int(z["demo"][i])
        inst = _load_instance(z, i, where)
        if inst is not None:
            meta["instance"] = inst
        dur = float(z["duration"][i])
        try:
            frames = {n: Frame(z["frames_A"][i, f], z["frames_b"][i, f]) for f, n in enumerate(names)}
            out.append(Demonstration(human[i], robot[i], frames, gripper[i], None if np.isnan(dur) else dur, meta))
        except TPInferError as exc:
            raise DataFileError(f"{where!r}: demonstration {i}: {exc}") from None
    return out


__all__ = ["FORMAT", "FORMATS", "REQUIRED_KEYS", "read_npz", "load_demos", "save_demos"]
