"""Demonstrations from data files (--data), Test 3 (leave one position out) and `validate`."""

import json

import numpy as np
import pytest

from scenarios import episode as protocol
from scenarios.cli import main
from scenarios.data import npz as dataset
from scenarios.episode.record import TIMING_KEYS
from scenarios.tasks import get_task
from tpinfer import Demonstration, Frame


def _strip(rec):
    return {k: v for k, v in rec.to_json().items() if k not in TIMING_KEYS | {"data"}}


@pytest.fixture(scope="module")
def cup_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "cuppile.npz"
    dataset.save_demos(path, protocol.generate_task_demos("cuppile", None, seed=0))
    return str(path)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["oracle", "tp-planar"])
def test_a_written_file_gives_the_generator_route_episodes(cup_file, method):
    """demos --out then --data: the same episode, field for field (timings and the data source aside)."""
    a = protocol.run_episode("cuppile", 1, 2, method, "test2", 0)
    b = protocol.run_episode("cuppile", 1, 2, method, "test2", 0, data=cup_file)
    assert b.data == cup_file and a.data is None
    assert _strip(a) == _strip(b)


def test_test3_trains_on_every_other_position(cup_file):
    task = get_task("cuppile")
    for data in (None, cup_file):
        train, test = protocol.episode_split(task, 2, 4, "test3", 0, data)
        assert len(train) == 4 * 9 and all(d.meta["position"] != 2 for d in train)
        assert test.meta["position"] == 2 and test.meta["demo"] == 4
    with pytest.raises(protocol.EpisodeSpecError, match="at least two"):
        protocol.check_episode(get_task("signature"), 1, 1, "test3")


def test_data_positions_and_demos_come_from_the_file(tmp_path):
    demos = protocol.demonstrations("drink", 3, 0)
    path = tmp_path / "two.npz"
    dataset.save_demos(path, [demos[1], demos[6]])  # demonstrations 2 and 7 of position 3 only
    numbered = protocol.numbered_demos("drink", 3, 0, str(path))
    assert list(numbered) == [2, 7]
    train, test = protocol.episode_split(get_task("drink"), 3, 7, "test2", 0, str(path))
    assert len(train) == 1 and np.array_equal(test.human, demos[6].human)


@pytest.mark.parametrize("argv,match", [
    (["run", "cuppile", "--data", "/nonexistent.npz"], "no such file"),
    (["run", "cuppile", "--data", "{cup}", "--position", "7"], "position 7 of task 'cuppile' is not in"),
    (["run", "tower", "--data", "{cup}"], "tower"),
    (["run", "cuppile", "--data", "{cup}", "--demo", "12"], "demonstration 12"),
    (["validate", "{noinst}"], "no task instance"),
])
def test_data_errors_are_one_line_and_exit_2(argv, match, cup_file, tmp_path, capsys):
    noinst = tmp_path / "noinst.npz"
    dataset.save_demos(noinst, [Demonstration(np.zeros((200, 3)), np.zeros((200, 3)),
                                              {"human": Frame(np.eye(3), np.zeros(3))}, meta={"demo": 1})])
    argv = [a.format(cup=cup_file, noinst=noinst) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("tpinfer-sim: error:") and match in err


@pytest.mark.slow
def test_validate_lists_what_cannot_judge(tmp_path, capsys):
    """A valid demonstration passes; one whose robot movement was moved off its cup is listed with why."""
    demos = protocol.demonstrations("drink", 2, 0)
    bad = Demonstration(demos[1].human, demos[1].robot + np.array([0.05, 0.0, 0.0]), demos[1].frames,
                        demos[1].gripper, demos[1].duration, dict(demos[1].meta))
    path = tmp_path / "mixed.npz"
    dataset.save_demos(path, [demos[0], bad])
    assert main(["validate", str(path), "--json"]) == 1  # a demonstration cannot judge: exit 1
    out = json.loads(capsys.readouterr().out)["outcomes"]
    assert [o["valid"] for o in out] == [True, False]
    assert main(["validate", str(path)]) == 1
    text = capsys.readouterr().out
    assert "drink position 2 demo 2: its own robot movement fails" in text and "1 of 2" in text
