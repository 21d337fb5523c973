"""Off-screen video of an episode: MP4 (H.264) or GIF, with polylines drawn into the scene.

Headless by default: the GL backend is chosen by :mod:`sim.gl` when ``sim``
is imported (``MUJOCO_GL=egl``, else ``osmesa``, when the user set none).
If ``mujoco`` was imported before ``sim`` (with ``MUJOCO_GL`` unset: GLFW,
which needs a display), the renderer points MuJoCo's off-screen context at
the headless backend before it makes one (:func:`sim.gl.use_headless_context`),
as long as PyOpenGL is not yet bound to another platform. Once a backend is
bound it cannot change inside the process: when no context can be made,
:class:`RenderError` says which ``MUJOCO_GL`` to set.

Presets (DESIGN.md measured software rendering at 640x480: about 55 ms a
frame without shadows, 300 ms with them):

- ``"fast"``: shadows, reflections and skybox off, no multisampling;
- ``"pretty"``: shadows, reflections and skybox on, 4x multisampling.

Typical use, with the episode calling the observer at the video rate::

    ep = Episode(scene)
    with VideoRecorder(ep.model, "cuppile.mp4", polylines={"predicted": plan.points}) as rec:
        ep.add_observer(observer(rec), rec.fps)
        ep.execute(plan)
        ep.settle(1.0)

or :class:`VideoObserver` with ``sim.episode.execute_plan``, which builds the
episode itself.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import imageio
import mujoco
import numpy as np

from sim import gl
from sim.errors import SimError


class RenderError(SimError):
    """Rendering cannot start (unknown camera, bad size or file, no GL context)."""


#: Render presets: scene flags and multisampling (``model.vis.quality.offsamples``).
PRESETS: dict[str, dict[str, Any]] = {
    "fast": {"shadow": False, "reflection": False, "skybox": False, "offsamples": 0},
    "pretty": {"shadow": True, "reflection": True, "skybox": True, "offsamples": 4},
}

#: Video file suffixes and their writers.
SUFFIXES = (".mp4", ".gif")
#: Bytes written (and removed) by :func:`check_video_path` to see that the file system takes data.
PROBE_BYTES = 65536

#: Colours (RGBA) given to polylines in insertion order when none is chosen.
PALETTE = (
    (0.12, 0.47, 0.71, 1.0),  # blue
    (1.00, 0.50, 0.05, 1.0),  # orange
    (0.17, 0.63, 0.17, 1.0),  # green
    (0.84, 0.15, 0.16, 1.0),  # red
    (0.58, 0.40, 0.74, 1.0),  # purple
    (0.55, 0.34, 0.29, 1.0),  # brown
)

#: Geoms reserved in the scene for the model itself (mujoco.Renderer's default).
_MODEL_GEOMS = 10000


def check_video_path(path: str | os.PathLike[str]) -> Path:
    """Check, before anything is rendered, that a video can be written to ``path``; returns it as a Path.

    Checks the suffix (:data:`SUFFIXES`), that ``path`` is not a folder and
    that its folder exists, then creates the file and writes and syncs
    :data:`PROBE_BYTES` bytes to it (a read-only or full file system fails
    here, not at the first frame); the probe is removed again (a file that
    did not exist before is deleted, an existing one is left empty: the video
    replaces it).

    Raises:
        RenderError: one line naming the path and what to fix.
    """
    p = Path(path)
    where = f"cannot write the video {str(p)!r}"
    if p.suffix.lower() not in SUFFIXES:
        raise RenderError(f"{where}: unsupported file type; use a {' or '.join(SUFFIXES)} suffix")
    if p.is_dir():
        raise RenderError(f"{where}: it is a folder; give a file name inside it, e.g. {str(p / 'episode.mp4')!r}")
    if not p.parent.is_dir():
        raise RenderError(f"{where}: folder {str(p.parent)!r} does not exist; create it first")
    existed = p.exists()
    try:
        with open(p, "wb") as f:
            f.write(bytes(PROBE_BYTES))
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        raise RenderError(f"{where}: {exc.strerror or exc}; choose a writable folder with free space") from None
    finally:
        _remove_probe(p, existed)
    return p


def _remove_probe(p: Path, existed: bool) -> None:
    """Undo :func:`check_video_path`'s probe: delete a new file, empty an existing one."""
    try:
        if not existed:
            p.unlink(missing_ok=True)
        elif p.is_file():
            os.truncate(p, 0)
    except OSError:  # nothing was created, or it cannot be touched: the writer reports what matters
        pass


def camera_names(model: mujoco.MjModel) -> list[str]:
    """Names of the model's cameras, in id order."""
    return [model.camera(i).name for i in range(model.ncam)]


def _camera_id(model: mujoco.MjModel, camera: str | int) -> int:
    if isinstance(camera, str):
        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cid < 0:
            names = ", ".join(camera_names(model)) or "none (use camera=-1, the free camera)"
            raise RenderError(f"unknown camera {camera!r}; the model's cameras: {names}")
        return cid
    cid = int(camera)
    if not -1 <= cid < model.ncam:
        raise RenderError(f"camera id {cid} out of range [-1, {model.ncam}); -1 is the free camera")
    return cid


def _check_size(width: int, height: int) -> None:
    if int(width) != width or int(height) != height or width < 2 or height < 2:
        raise RenderError(f"image size must be whole pixels >= 2, got {width}x{height}")


def _check_preset(preset: str) -> dict[str, Any]:
    if preset not in PRESETS:
        raise RenderError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    return PRESETS[preset]


def _make_renderer(model: mujoco.MjModel, width: int, height: int, preset: str, max_geom: int) -> mujoco.Renderer:
    """A mujoco.Renderer with the preset applied; grows the model's off-screen buffer if it is too small.

    The model's ``vis.global_.offwidth/offheight`` and ``vis.quality.offsamples``
    are set only while the GL context is made, then restored.
    """
    cfg = _check_preset(preset)
    g, q = model.vis.global_, model.vis.quality
    saved = (g.offwidth, g.offheight, q.offsamples)
    g.offwidth, g.offheight = max(g.offwidth, int(width)), max(g.offheight, int(height))
    q.offsamples = cfg["offsamples"]
    gl.use_headless_context()
    try:
        renderer = mujoco.Renderer(model, int(height), int(width), max_geom=max_geom)
    except Exception as exc:  # GL backends raise anything from ImportError to EGL errors
        backend = os.environ.get("MUJOCO_GL", "<unset>")
        raise RenderError(
            f"cannot create an off-screen GL context with MUJOCO_GL={backend} ({type(exc).__name__}: {exc}); "
            "install Mesa's libEGL (or libOSMesa) and set MUJOCO_GL=egl (or osmesa) before importing sim or mujoco"
        ) from None
    finally:
        g.offwidth, g.offheight, q.offsamples = saved
    flags = renderer.scene.flags
    flags[mujoco.mjtRndFlag.mjRND_SHADOW] = cfg["shadow"]
    flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = cfg["reflection"]
    flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = cfg["skybox"]
    return renderer


def _as_polyline(name: str, pts: Any) -> np.ndarray:
    p = np.asarray(pts, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
        raise RenderError(
            f"polyline {name!r} must be a (K, 3) array of world points in [m] with K >= 2, got shape {p.shape}"
        )
    if not np.all(np.isfinite(p)):
        raise RenderError(f"polyline {name!r} holds NaN or inf; pass finite points in [m]")
    return p


def _as_rgba(name: str, c: Any) -> np.ndarray:
    rgba = np.asarray(c, dtype=np.float32).reshape(-1)
    if rgba.shape == (3,):
        rgba = np.append(rgba, np.float32(1.0))
    if rgba.shape != (4,) or not np.all((rgba >= 0) & (rgba <= 1)):
        raise RenderError(f"colour of polyline {name!r} must be RGB or RGBA in [0, 1], got {c!r}")
    return rgba


def simplify_polyline(points: np.ndarray, tol: float) -> np.ndarray:
    """The points of a polyline that keep it within ``tol`` [m] of the original (Ramer-Douglas-Peucker).

    A smooth 200-step trajectory keeps a few dozen points at 0.5 mm; the ends
    are always kept.
    """
    pts = np.asarray(points, dtype=float)
    if len(pts) < 3 or tol <= 0:
        return pts
    keep = np.zeros(len(pts), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(pts) - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        a, b = pts[i], pts[j]
        ab = b - a
        rel = pts[i + 1 : j] - a
        s = np.clip(rel @ ab / max(float(ab @ ab), 1e-24), 0.0, 1.0)
        d = np.linalg.norm(rel - s[:, None] * ab, axis=1)
        k = int(np.argmax(d))
        if d[k] > tol:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return pts[keep]


#: How polylines are drawn: ``"line"`` GL lines of a width in pixels (cheap in
#: software rendering: 200 segments add about 6 ms a frame at 640x480), or
#: ``"tube"`` shaded capsules of a radius in [m] (about 35 ms for 200).
LINE_STYLES = ("line", "tube")


def draw_polyline(
    scene: mujoco.MjvScene, points: np.ndarray, rgba: np.ndarray, size: float, style: str = "line"
) -> int:
    """Append a polyline to ``scene``: segments joining consecutive points.

    Args:
        scene: the scene after ``mjv_updateScene``.
        points: (K, 3) world points, in [m].
        rgba: (4,) colour in [0, 1].
        size: line width in [px] for ``style="line"``, capsule radius in [m] for ``"tube"``.
        style: one of :data:`LINE_STYLES`.

    Respects ``scene.maxgeom``: when the free slots do not hold every segment,
    the polyline is drawn through fewer points (its ends always kept).
    Returns the number of segments drawn.
    """
    if style not in LINE_STYLES:
        raise RenderError(f"unknown line style {style!r}; choose one of {', '.join(LINE_STYLES)}")
    kind = mujoco.mjtGeom.mjGEOM_LINE if style == "line" else mujoco.mjtGeom.mjGEOM_CAPSULE
    free = scene.maxgeom - scene.ngeom
    if free <= 0:
        return 0
    pts = points
    if len(pts) - 1 > free:
        idx = np.unique(np.r_[np.linspace(0, len(pts) - 1, free + 1).round().astype(int)])
        pts = pts[idx]
    mat = np.eye(3).reshape(-1)
    zero = np.zeros(3)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, kind, zero, zero, mat, rgba)
        mujoco.mjv_connector(geom, kind, size, a, b)
        scene.ngeom += 1
    return len(pts) - 1


class VideoRecorder:
    """Render frames of a simulation off-screen and write them to an MP4 or GIF.

    Args:
        model: the compiled model (its off-screen buffer grows if smaller than the image).
        path: output file; ``.mp4`` (H.264 via imageio-ffmpeg, yuv420p, streamed to
            ffmpeg) or ``.gif`` (Pillow keeps every frame in memory until
            :meth:`close`, about 0.9 MB a frame at 640x480, and merges identical
            consecutive frames into one longer frame: meant for short clips).
        camera: a camera name of the model (``"overview"``, ``"top"``, ...) or an
            id (-1: the free camera).
        width, height: image size in pixels (even numbers for MP4: yuv420p halves
            the chroma planes).
        fps: frame rate of the video, in [1/s]; the caller captures at this rate
            (see :func:`observer`).
        preset: ``"fast"`` or ``"pretty"`` (:data:`PRESETS`).
        polylines: ``{name: (K, 3)}`` world points in [m] drawn into every frame
            (e.g. the predicted robot trajectory, the reference signature).
        colors: ``{name: RGB or RGBA}`` in [0, 1]; others take :data:`PALETTE`.
        line_style: ``"line"`` (GL lines, fast) or ``"tube"`` (shaded capsules
            that catch light and cast shadows in the pretty preset), :data:`LINE_STYLES`.
        line_width: width of ``"line"`` polylines, in [px] (3 px: visible at
            640x480 without hiding objects).
        line_radius: radius of ``"tube"`` polylines, in [m] (3 mm: about one
            pixel at 1 m from the camera at 640x480).
        simplify_tol: polylines are thinned to the points that keep them within
            this distance, in [m] (:func:`simplify_polyline`; 0 keeps every point).
        caption: a line written across the top of every frame (e.g. the method and the
            observed fraction), or None; :meth:`finish` adds the outcome at the end.

    Raises:
        RenderError: unknown camera, bad size, suffix, preset, polyline or
            directory, or no GL context.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        path: str | os.PathLike[str],
        *,
        camera: str | int = "overview",
        width: int = 640,
        height: int = 480,
        fps: float = 30,
        preset: str = "fast",
        polylines: Mapping[str, Any] | None = None,
        colors: Mapping[str, Any] | None = None,
        line_style: str = "line",
        line_width: float = 3.0,
        line_radius: float = 0.003,
        simplify_tol: float = 0.0005,
        caption: str | None = None,
    ) -> None:
        self._renderer = None
        self.caption = None if caption is None else str(caption)
        self._last: np.ndarray | None = None
        self._writer = None
        self.frames = 0
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in SUFFIXES:
            raise RenderError(f"unsupported video file {str(self.path)!r}; use a {' or '.join(SUFFIXES)} suffix")
        _check_size(width, height)
        if suffix == ".mp4" and (width % 2 or height % 2):
            raise RenderError(f"MP4 (yuv420p) needs an even width and height, got {width}x{height}")
        if not (np.isfinite(fps) and fps > 0):
            raise RenderError(f"fps must be a positive number of frames per second, got {fps}")
        if line_style not in LINE_STYLES:
            raise RenderError(f"unknown line_style {line_style!r}; choose one of {', '.join(LINE_STYLES)}")
        if not (np.isfinite(line_width) and line_width > 0):
            raise RenderError(f"line_width must be a positive number of pixels, got {line_width}")
        if not (np.isfinite(line_radius) and line_radius > 0):
            raise RenderError(f"line_radius must be a positive length in [m], got {line_radius}")
        if not (np.isfinite(simplify_tol) and simplify_tol >= 0):
            raise RenderError(f"simplify_tol must be a length >= 0 in [m], got {simplify_tol}")
        _check_preset(preset)
        self.camera_id = _camera_id(model, camera)
        check_video_path(self.path)  # after the cheap checks, before the GL context and the writer
        self.model = model
        self.camera = camera
        self.width, self.height, self.fps, self.preset = int(width), int(height), float(fps), preset
        self.line_style = line_style
        self._line_size = float(line_width if line_style == "line" else line_radius)
        self.simplify_tol = float(simplify_tol)
        self._colors = dict(colors or {})
        self.polylines: dict[str, np.ndarray] = {}
        self._rgba: dict[str, np.ndarray] = {}
        self.set_polylines(polylines or {})
        n_seg = sum(len(p) - 1 for p in self.polylines.values())
        self._renderer = _make_renderer(model, width, height, preset, _MODEL_GEOMS + max(n_seg, 1000))
        self._option = mujoco.MjvOption()
        self._option.geomgroup[3] = 1  # the human's safety capsules (sim.human_body), translucent
        self._cam = mujoco.MjvCamera()
        if self.camera_id == -1:
            mujoco.mjv_defaultFreeCamera(model, self._cam)
        else:
            self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self._cam.fixedcamid = self.camera_id
        self._writer = self._open_writer(suffix)

    def _open_writer(self, suffix: str) -> Any:
        try:
            if suffix == ".mp4":
                return imageio.get_writer(
                    self.path,
                    format="FFMPEG",
                    mode="I",
                    fps=self.fps,
                    codec="libx264",
                    pixelformat="yuv420p",
                    macro_block_size=2,
                    ffmpeg_log_level="quiet",  # its failures come back as RenderError, not as ffmpeg chatter
                    output_params=["-preset", "veryfast"],
                )
            return imageio.get_writer(self.path, mode="I", duration=1000.0 / self.fps, loop=0)
        except Exception as exc:
            self._renderer.close()
            raise RenderError(f"cannot open {str(self.path)!r} for writing: {exc}") from None

    def set_polylines(self, polylines: Mapping[str, Any]) -> None:
        """Replace the drawn polylines (``{name: (K, 3)}`` in [m]); names keep their colours.

        The scene holds room for the polylines given at construction (at least
        1000 segments); longer ones set later are drawn through fewer points
        (:func:`draw_polyline`).
        """
        tol = self.simplify_tol
        lines = {str(k): simplify_polyline(_as_polyline(str(k), v), tol) for k, v in polylines.items()}
        for name in lines:
            if name not in self._rgba:
                c = self._colors.get(name, PALETTE[len(self._rgba) % len(PALETTE)])
                self._rgba[name] = _as_rgba(name, c)
        self.polylines = lines

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """One frame of ``data`` from the recorder's camera with the polylines, (H, W, 3) uint8; not written."""
        if self._renderer is None:
            raise RenderError("the recorder is closed; open a new VideoRecorder")
        r = self._renderer
        mujoco.mjv_updateScene(self.model, data, self._option, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, r.scene)
        for name, pts in self.polylines.items():
            draw_polyline(r.scene, pts, self._rgba[name], self._line_size, self.line_style)
        frame = r.render()
        return frame if self.caption is None else write_caption(frame, self.caption)

    def capture(self, data: mujoco.MjData) -> np.ndarray:
        """Render one frame of ``data`` and append it to the video; returns the frame (H, W, 3) uint8."""
        frame = self.render(data)
        try:
            self._writer.append_data(frame)
        except Exception as exc:  # ffmpeg stopped (disk full, file removed): one line, not its pipe error
            raise self._write_error(exc) from None
        self.frames += 1
        self._last = frame
        return frame

    def finish(self, outcome: str, seconds: float = 1.5) -> None:
        """Append ``seconds`` [s] of the last frame captioned with ``outcome`` (after the caption)."""
        if self._last is None or self._writer is None:
            return
        text = outcome if self.caption is None else f"{self.caption} | {outcome}"
        frame = write_caption(self._last, text)
        for _ in range(max(1, round(seconds * self.fps))):
            try:
                self._writer.append_data(frame)
            except Exception as exc:
                raise self._write_error(exc) from None
            self.frames += 1

    def _write_error(self, exc: BaseException) -> RenderError:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        return RenderError(f"cannot write the video {str(self.path)!r} ({first}); check the free space and the path")

    def close(self) -> int:
        """Finish the file and free the GL context; returns the number of frames written. Idempotent."""
        writer, self._writer = self._writer, None
        try:
            if writer is not None:
                writer.close()
        except Exception as exc:
            raise self._write_error(exc) from None
        finally:
            self._close_renderer()
        return self.frames

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: nothing left to free
            pass


def write_caption(frame: np.ndarray, text: str) -> np.ndarray:
    """A copy of ``frame`` (H, W, 3) uint8 with ``text`` in white on a dark band across its top."""
    from PIL import Image, ImageDraw  # Pillow comes with imageio

    img = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(img)
    band = max(14, img.height // 24)
    draw.rectangle([0, 0, img.width, band + 4], fill=(20, 20, 20))
    draw.text((6, 3), text, fill=(255, 255, 255))
    return np.asarray(img)


def observer(recorder: VideoRecorder) -> Callable[[Any], None]:
    """An episode observer ``fn(ep)`` that captures ``ep.data`` into ``recorder``.

    Register it at the video rate: ``ep.add_observer(observer(rec), rec.fps)``;
    the function also carries that rate as ``fn.hz``.
    """

    def capture(ep: Any) -> None:
        recorder.capture(ep.data)

    capture.hz = recorder.fps  # type: ignore[attr-defined]
    return capture


class VideoObserver:
    """An episode observer that opens its :class:`VideoRecorder` on the first call, on ``ep.model``.

    For runners that build the episode themselves (``sim.episode.execute_plan``)::

        video = VideoObserver("cuppile.mp4", polylines={"predicted": plan.points})
        execute_plan(scene, human, plan, preds, observers=[(video, video.hz)])
        n_frames = video.close()

    The file is checked when the observer is made (:func:`check_video_path`),
    so an unwritable path fails before the episode runs. The scene's reference
    markers (``ep.scene.markers``, e.g. the true signature) are drawn as well
    unless ``markers=False``. Keyword arguments go to :class:`VideoRecorder`;
    they are checked when the recorder opens.

    Raises:
        RenderError: the video cannot be written to ``path`` (one line: the path and what to fix).
    """

    def __init__(self, path: str | os.PathLike[str], *, markers: bool = True, **recorder_kw: Any) -> None:
        self.path = check_video_path(path)
        self.markers = markers
        self.recorder_kw = recorder_kw
        self.recorder: VideoRecorder | None = None
        self._frames = 0

    @property
    def hz(self) -> float:
        """Capture rate = the video's frame rate, in [1/s]."""
        return float(self.recorder_kw.get("fps", 30))

    def __call__(self, ep: Any) -> None:
        if self.recorder is None:
            kw = dict(self.recorder_kw)
            lines = dict(getattr(getattr(ep, "scene", None), "markers", None) or {}) if self.markers else {}
            lines.update(kw.pop("polylines", None) or {})
            self.recorder = VideoRecorder(ep.model, self.path, polylines=lines, **kw)
        self.recorder.capture(ep.data)

    def finish(self, outcome: str) -> None:
        """Hold the last frame a moment with ``outcome`` in its caption (:meth:`VideoRecorder.finish`)."""
        if self.recorder is not None:
            self.recorder.finish(outcome)

    def close(self) -> int:
        """Finish the video; returns the number of frames written (0 when never called)."""
        if self.recorder is not None:
            self._frames = self.recorder.close()
        return self._frames


def render_fps(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    width: int = 640,
    height: int = 480,
    n: int = 30,
    preset: str = "fast",
    camera: str | int | None = None,
) -> float:
    """Rendered frames per second (scene update + render + read-back, no encoding), in [1/s].

    Renders ``n`` frames of ``data`` after two warm-up frames. ``camera``:
    a name or id; None takes ``"overview"`` when the model has it, else the
    free camera.
    """
    _check_size(width, height)
    if int(n) != n or n < 1:
        raise RenderError(f"n must be a whole number of frames >= 1, got {n}")
    if camera is None:
        camera = "overview" if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overview") >= 0 else -1
    cid = _camera_id(model, camera)
    renderer = _make_renderer(model, width, height, preset, _MODEL_GEOMS)
    try:
        for _ in range(2):
            renderer.update_scene(data, cid)
            renderer.render()
        t0 = time.perf_counter()
        for _ in range(int(n)):
            renderer.update_scene(data, cid)
            renderer.render()
        return int(n) / (time.perf_counter() - t0)
    finally:
        renderer.close()


__all__ = [
    "PRESETS",
    "PALETTE",
    "SUFFIXES",
    "RenderError",
    "VideoObserver",
    "VideoRecorder",
    "camera_names",
    "check_video_path",
    "write_caption",
    "draw_polyline",
    "simplify_polyline",
    "LINE_STYLES",
    "observer",
    "render_fps",
]
