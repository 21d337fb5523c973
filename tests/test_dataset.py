"""npz data files: the DESIGN.md schema, the round trip, and refusal of bad files."""

import io
import pickle
import zipfile

import numpy as np
import pytest

from scenarios.data.npz import REQUIRED_KEYS, load_demos, save_demos
from scenarios.episode import generate_task_demos
from scenarios.tasks import get_task
from tpinfer import DataFileError, Demonstration, Frame


@pytest.fixture(scope="module")
def tower_demos():
    return get_task("tower").generate(2, np.random.default_rng(5))


def test_file_follows_the_design_schema(tmp_path, tower_demos):
    path = save_demos(tmp_path / "tower.npz", tower_demos)
    with np.load(path, allow_pickle=False) as z:
        N, F = len(tower_demos), len(tower_demos[0].frames)
        assert z["human"].shape == z["robot"].shape == (N, 200, 3)
        assert z["gripper"].shape == (N, 200) and z["duration"].shape == (N,)
        assert z["position"].tolist() == [2] * N and z["demo"].tolist() == list(range(1, N + 1))
        assert z["frame_names"].dtype.kind == "U" and list(z["frame_names"]) == list(tower_demos[0].frames)
        assert z["frames_A"].shape == (N, F, 3, 3) and z["frames_b"].shape == (N, F, 3)
        assert all(z[k].dtype != object for k in z.files)
        i = list(z["frame_names"]).index("object")
        assert np.array_equal(z["frames_b"][3, i], tower_demos[3].frames["object"].b)


def test_round_trip_is_exact(tmp_path, tower_demos):
    back = load_demos(save_demos(tmp_path / "t.npz", tower_demos))
    assert len(back) == len(tower_demos)
    for a, b in zip(tower_demos, back, strict=True):
        assert np.array_equal(a.human, b.human) and np.array_equal(a.robot, b.robot)
        assert np.array_equal(a.gripper, b.gripper) and a.duration == b.duration
        assert set(a.frames) == set(b.frames) and all(a.frames[n].allclose(b.frames[n], 0.0) for n in a.frames)
        assert a.meta == b.meta
    task = get_task("tower")
    assert task.scene(back[0]) == task.scene(tower_demos[0])  # a loaded demo still builds its scene


def test_two_dimensional_demos_and_unknown_durations_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    demos = [Demonstration(rng.normal(size=(50, 2)), rng.normal(size=(50, 2)),
                           {"human": Frame.identity(2), "object": Frame.from_yaw(0.3, [1.0, 2.0], dim=2)})
             for _ in range(3)]
    back = load_demos(save_demos(tmp_path / "d2.npz", demos))
    assert back[1].dim == 2 and back[1].duration is None and np.array_equal(back[2].human, demos[2].human)


def test_save_refuses_mixed_or_empty_sets(tmp_path, tower_demos):
    with pytest.raises(DataFileError, match="no demonstrations"):
        save_demos(tmp_path / "e.npz", [])
    cup = get_task("cuppile").generate(1, np.random.default_rng(0))[0]
    with pytest.raises(DataFileError, match="frames"):
        save_demos(tmp_path / "m.npz", [tower_demos[0], cup])
    with pytest.raises(DataFileError, match="cannot write"):
        save_demos(tmp_path / "missing_dir" / "x.npz", tower_demos)


class _Exploit:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_pickled_content_is_refused_without_running_it(tmp_path, tower_demos):
    path = save_demos(tmp_path / "ok.npz", tower_demos)
    marker = tmp_path / "pwned"
    bad = tmp_path / "pickled.npz"
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["human"] = np.array([_Exploit(str(marker))], dtype=object)
    np.savez(bad, **arrays)
    with pytest.raises(DataFileError, match="pickled"):
        load_demos(bad)
    assert not marker.exists()
    raw = tmp_path / "raw.npz"
    raw.write_bytes(pickle.dumps({"human": np.zeros(3)}))
    with pytest.raises(DataFileError, match="not an npz"):
        load_demos(raw)


def test_corrupt_truncated_incomplete_files_raise_data_file_errors(tmp_path, tower_demos):
    path = save_demos(tmp_path / "ok.npz", tower_demos)
    data = path.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFileError, match="corrupt"):
        load_demos(tmp_path / "trunc.npz")
    with pytest.raises(DataFileError, match="no such file"):
        load_demos(tmp_path / "nothing.npz")
    np.save(tmp_path / "one.npy", np.zeros(3))
    with pytest.raises(DataFileError, match="npy"):
        load_demos(tmp_path / "one.npy")
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    for key in REQUIRED_KEYS:
        part = {k: v for k, v in arrays.items() if k != key}
        np.savez(tmp_path / f"no_{key}.npz", **part)
        with pytest.raises(DataFileError, match=key):
            load_demos(tmp_path / f"no_{key}.npz")
    for key, value in (("robot", arrays["robot"][:, :100]), ("frames_A", arrays["frames_A"][:, :, :2]),
                       ("human", np.where(np.arange(200)[None, :, None] == 7, np.nan, arrays["human"])),
                       ("frames_A", np.zeros_like(arrays["frames_A"])),
                       ("meta_json", np.array(["{not json"] * len(tower_demos)))):
        np.savez(tmp_path / "bad.npz", **{**arrays, key: value})
        with pytest.raises(DataFileError):
            load_demos(tmp_path / "bad.npz")


def test_a_zip_with_a_bad_member_is_corrupt(tmp_path, tower_demos):
    path = save_demos(tmp_path / "ok.npz", tower_demos)
    buf = io.BytesIO()
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(buf, "w") as zout:
        for item in zin.infolist():
            payload = zin.read(item.filename)
            zout.writestr(item, payload[:40] if item.filename == "robot.npy" else payload)
    (tmp_path / "member.npz").write_bytes(buf.getvalue())
    with pytest.raises(DataFileError):
        load_demos(tmp_path / "member.npz")


def test_generate_task_demos_is_the_evaluation_s_set():
    from scenarios import episode as protocol

    demos = generate_task_demos("drink", [2, 3], seed=4)
    ref = protocol.demonstrations("drink", 3, 4)
    assert len(demos) == 18 and np.array_equal(demos[9].human, ref[0].human)
    again = generate_task_demos(get_task("drink"), [2, 3], seed=4)
    assert all(np.array_equal(a.robot, b.robot) for a, b in zip(demos, again, strict=True))
    assert not np.array_equal(generate_task_demos("drink", [2], seed=5)[0].human, demos[0].human)
    assert len(generate_task_demos("signature", seed=0)) == 9
