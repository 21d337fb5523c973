"""A recording with the human's elbow marker: the replayed arm points at it (``hands.human_elbow``).

From the recording fixtures' generator (tests/fixtures/make_recordings.py): demonstration 1 of
cuppile position 1 as a C3D session, with an extra marker ``human_elbow`` 6 cm to the outside of
the two-link elbow. The import carries it (``demo.meta["human_elbow"]``, also through the data
file), the task's replay gives it to the simulator, and the upper arm's capsule points at it;
without the marker the arm takes the two-link elbow.
"""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from scenarios.cli import main
from scenarios.data import load_demos
from scenarios.data.c3d import write_c3d
from scenarios.layout.instance import instance_of
from scenarios.tasks import get_task
from sim.episode import Episode
from sim.human import HumanPlayer
from sim.human_body import body_name, body_segments

FIX = Path(__file__).parent / "fixtures"
sys.path.insert(0, str(FIX))
from make_recordings import MAPPING_HEAD, demos, session, to_mocap  # noqa: E402

pytestmark = pytest.mark.slow
OUT = np.array([1.0, 0.0, 0.0])  # the seat of position 1 faces +y: the right arm's outside is +x


def _session_with_elbow(tmp_path: Path) -> tuple[Path, Path]:
    task = get_task("cuppile")
    d1 = demos()[0]
    t, markers, frame_at, windows = session([d1])
    scene = task.scene(d1)
    hand = markers["human_hand"]
    seen = np.isfinite(hand).all(axis=1)
    elbow = np.full_like(hand, np.nan)
    elbow[seen] = body_segments(scene, hand[seen]).ends["upper_arm"][1] + 0.06 * OUT
    markers["human_elbow"] = elbow
    fm = {}
    for f in ("human", "robot", "object"):
        for s, off in zip("oxy", ([0, 0, 0], [0.06, 0, 0], [0, 0.06, 0]), strict=True):
            fm[f"{f}_{s}"] = np.array([fr[f].apply(off) if fr is not None else [np.nan] * 3 for fr in frame_at])
    c3d = tmp_path / "with_elbow.c3d"
    write_c3d(c3d, t, {k: to_mocap(v) for k, v in {**markers, **fm}.items()}, units="mm", up="y")
    a, b = windows[0]
    mapping = tmp_path / "m.toml"
    mapping.write_text(MAPPING_HEAD.replace('robot = "robot_hand"', 'robot = "robot_hand"\nhuman_elbow = "human_elbow"')
                       + f'\n[[demos]]\nfile = "{c3d.name}"\ntime = [{a:.2f}, {b:.2f}]\nposition = 1\ndemo = 1\n')
    return c3d, mapping


def test_an_imported_elbow_marker_points_the_replayed_arm(tmp_path, capsys):
    c3d, mapping = _session_with_elbow(tmp_path)
    data = tmp_path / "rec.npz"
    assert main(["import", "cuppile", str(c3d), "--mapping", str(mapping), "--out", str(data)]) == 0
    capsys.readouterr()
    (demo,) = load_demos(data)
    assert np.asarray(demo.meta["human_elbow"]).shape == (demo.steps, 3)
    task = get_task("cuppile")
    scene, replay = task.scene(demo), task.human_replay(demo)
    assert replay.elbow.shape == (replay.times.size, 3) and np.isnan(replay.elbow[-1]).all()  # the withdrawal
    ep = Episode(scene)
    player = HumanPlayer(ep.model, ep.data, scene, replay, ep.control_dt)
    i = demo.steps // 2
    player.apply(float(replay.times[i]))
    mujoco.mj_kinematics(ep.model, ep.data)
    b = ep.model.body(body_name("upper_arm")).id
    axis = ep.data.xmat[b].reshape(3, 3)[:, 2]  # the capsule's axis, shoulder to elbow
    shoulder = ep.data.xpos[b] - 0.5 * scene.human_body.upper_arm * axis
    to_marker = replay.elbow[i] - shoulder
    assert axis @ to_marker / np.linalg.norm(to_marker) == pytest.approx(1.0, abs=1e-6)
    # without the marker, the two-link elbow: 6 cm away from the marker
    two_link = body_segments(scene, replay.points[i:i + 1]).ends["upper_arm"][1][0]
    assert np.linalg.norm(two_link - replay.elbow[i]) == pytest.approx(0.06, abs=0.005)
    assert instance_of(demo).task == "cuppile"
