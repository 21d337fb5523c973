"""The sweep runner: results on disk, resume after a kill, determinism over workers, Ray."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from scenarios import episode as protocol
from scenarios import sweep
from scenarios.sweep import EpisodeSpec, load_results, plan_sweep, run_sweep

HERE = Path(__file__).resolve().parent


def fake_episode(task, position, demo, method, protocol_name, seed):
    """A deterministic stand-in for protocol.run_episode (importable by spawned workers)."""
    log = os.environ.get("SWEEP_CALL_LOG")
    if log:
        with open(log, "a") as fh:
            fh.write(f"{task},{position},{demo},{protocol_name},{method}\n")
    delay = float(os.environ.get("SWEEP_FAKE_SLEEP", "0"))
    if delay:
        time.sleep(delay)
    if method == "boom":
        raise RuntimeError("fake method exploded")
    ep_seed = protocol.episode_seed(seed, task, position, demo, protocol_name, method)
    rng = np.random.default_rng(ep_seed)
    err = float(rng.uniform(0.0, 0.04))
    return {
        "task": task, "position": position, "demo": demo, "method": method, "protocol": protocol_name,
        "seed": seed, "episode_seed": ep_seed, "success": err < 0.02, "predicates": {"on_top": err < 0.02},
        "task_error_m": err, "rmse_m": float(rng.uniform(0.01, 0.1)), "jerk": float(rng.uniform(1, 10)),
        "sim_time_s": 3.0, "wall_time_s": float(time.perf_counter()), "failure": None,
    }


def _specs(n_demos=3, methods=("tp", "promp"), seed=7):
    return [EpisodeSpec("faketask", 1, d, p, m, seed)
            for d in range(1, n_demos + 1) for p in ("test1", "test2") for m in methods]


def _strip(results):
    """The records without their timings and code version (the checkout's name, which a commit made between two
    runs changes: not a result)."""
    return sorted(json.dumps({k: v for k, v in r.items() if k not in {*protocol.TIMING_KEYS, "code_version"}},
                             sort_keys=True) for r in results)


def test_results_are_written_one_line_per_episode(tmp_path):
    specs = _specs()
    res = run_sweep(specs, tmp_path, workers=1, progress=False, episode_fn=fake_episode)
    assert [sweep.result_key(r) for r in res] == [s.key for s in specs]
    lines = (tmp_path / "results.jsonl").read_text().splitlines()
    assert len(lines) == len(specs)
    assert {sweep.result_key(json.loads(x)) for x in lines} == {s.key for s in specs}


def test_an_exception_is_a_failure_and_the_sweep_goes_on(tmp_path):
    specs = _specs(n_demos=1, methods=("boom", "tp"))
    res = run_sweep(specs, tmp_path, workers=1, progress=False, episode_fn=fake_episode)
    boom = [r for r in res if r["method"] == "boom"]
    ok = [r for r in res if r["method"] == "tp"]
    assert boom and all(r["failure"].startswith("internal error: RuntimeError") for r in boom)
    assert all(r["video"] is None and r["rmse_m"] is None and "method_fit_s" in r for r in boom)  # every key
    assert ok and all(r["failure"] is None for r in ok)


def test_resume_skips_done_episodes_and_ignores_a_torn_line(tmp_path, monkeypatch):
    log = tmp_path / "calls.log"
    monkeypatch.setenv("SWEEP_CALL_LOG", str(log))
    specs = _specs()
    run_sweep(specs[:5], tmp_path, workers=1, progress=False, episode_fn=fake_episode)  # as a sweep stopped after 5
    first = load_results(tmp_path / "results.jsonl")
    assert len(first) == 5
    with open(tmp_path / "results.jsonl", "ab") as fh:  # a line torn by a kill
        fh.write(b'{"task": "faketask", "position": 1, "de')
    log.write_text("")
    res = run_sweep(specs, tmp_path, workers=1, progress=False, episode_fn=fake_episode)
    assert len(res) == len(specs)
    recomputed = log.read_text().splitlines()
    assert len(recomputed) == len(specs) - 5
    done_first = {sweep.result_key(r) for r in first}
    for line in recomputed:
        t, p, d, proto, m = line.split(",")
        assert (t, int(p), int(d), proto, m, 7) not in done_first
    on_disk = load_results(tmp_path / "results.jsonl")
    assert sorted(sweep.result_key(r) for r in on_disk) == sorted(s.key for s in specs)


def test_corrupt_middle_line_is_a_data_file_error(tmp_path):
    (tmp_path / "results.jsonl").write_text('{"bad json\n{"task": 1}\n')
    from tpinfer import DataFileError

    with pytest.raises(DataFileError, match="line 1"):
        load_results(tmp_path / "results.jsonl")


def test_killed_sweep_resumes_with_exactly_one_result_per_episode(tmp_path):
    log = tmp_path / "calls.log"
    env = dict(os.environ, SWEEP_CALL_LOG=str(log), SWEEP_FAKE_SLEEP="0.3")
    code = (
        f"import sys; sys.path.insert(0, {str(HERE)!r})\n"
        "from test_sweep import fake_episode, _specs\n"
        "from scenarios.sweep import run_sweep\n"
        f"run_sweep(_specs(n_demos=4), {str(tmp_path)!r}, workers=2, progress=False, episode_fn=fake_episode)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, start_new_session=True)
    path = tmp_path / "results.jsonl"
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline:
            if path.exists() and len(path.read_bytes().splitlines()) >= 3:
                break
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, mid-run
    finally:
        proc.wait(timeout=30)
    first = load_results(path)
    n_specs = len(_specs(n_demos=4))
    assert 3 <= len(first) < n_specs
    log.write_text("")
    os.environ["SWEEP_CALL_LOG"] = str(log)
    try:
        res = run_sweep(_specs(n_demos=4), tmp_path, workers=1, progress=False, episode_fn=fake_episode)
    finally:
        del os.environ["SWEEP_CALL_LOG"]
    on_disk = load_results(path)
    keys = [sweep.result_key(r) for r in on_disk]
    assert len(keys) == len(set(keys)) == n_specs == len(res)
    assert len(log.read_text().splitlines()) == n_specs - len(first)


def test_one_and_two_workers_give_identical_results(tmp_path):
    specs = _specs(n_demos=3)
    one = run_sweep(specs, tmp_path / "one", workers=1, progress=False, episode_fn=fake_episode)
    two = run_sweep(list(reversed(specs)), tmp_path / "two", workers=2, progress=False, episode_fn=fake_episode)
    assert _strip(one) == _strip(two)
    assert any(r["wall_time_s"] != s["wall_time_s"] for r, s in zip(one, reversed(two), strict=True))


def test_plan_rejects_bad_input():
    from scenarios.methods import UnknownMethodError
    from scenarios.tasks.base import UnknownTaskError

    with pytest.raises(UnknownTaskError):
        plan_sweep(["nosuchtask"], ["tp"])
    with pytest.raises(UnknownMethodError):
        plan_sweep(["cuppile"], ["nosuchmethod"])
    with pytest.raises(protocol.EpisodeSpecError):
        plan_sweep(["cuppile"], ["tp"], protocols=["test9"])


def test_bad_executor_and_workers():
    with pytest.raises(sweep.SweepError, match="executor"):
        run_sweep([], "unused", executor="dask", progress=False)
    with pytest.raises(sweep.SweepError, match="workers"):
        run_sweep([], "unused", workers=0, progress=False)


def test_jsonable_turns_numpy_and_nan_into_json():
    out = sweep.jsonable({"a": np.float64(1.5), "b": np.int64(2), "c": np.bool_(True), "d": float("nan"),
                          "e": np.arange(2)})
    assert out == {"a": 1.5, "b": 2, "c": True, "d": None, "e": [0, 1]}
    json.dumps(out, allow_nan=False)


def test_ray_executor_runs_the_same_episodes(tmp_path):
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'tpinfer-sim[ray]')")
    specs = _specs(n_demos=1, methods=("tp",))
    local = run_sweep(specs, tmp_path / "local", workers=1, progress=False, episode_fn=fake_episode)
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join([str(HERE), *sys.path])}})
    try:
        remote = run_sweep(specs, tmp_path / "ray", executor="ray", progress=False, episode_fn=fake_episode)
    finally:
        ray.shutdown()
    assert len(remote) == 2
    assert _strip(local) == _strip(remote)


def blas_probe(task, position, demo, method, protocol_name, seed):
    """Reports the BLAS / OpenMP thread settings seen inside the worker."""
    from threadpoolctl import threadpool_info

    return {"omp_env": os.environ.get("OMP_NUM_THREADS"), "openblas_env": os.environ.get("OPENBLAS_NUM_THREADS"),
            "threads": sorted({p["num_threads"] for p in threadpool_info()}), "failure": None, "success": True}


def test_workers_pin_blas_to_one_thread(tmp_path, monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    res = run_sweep(_specs(n_demos=1, methods=("tp",)), tmp_path, workers=2, progress=False, episode_fn=blas_probe)
    assert len(res) == 2
    for r in res:
        assert r["omp_env"] == "1" and r["openblas_env"] == "1"
        assert r["threads"] in ([1], []), r["threads"]
    assert "OMP_NUM_THREADS" not in os.environ  # the parent's environment is restored


def test_plan_covers_every_combination_and_skips_positions_a_task_lacks():
    from scenarios.tasks import get_task

    full = plan_sweep(["cuppile", "signature"], ["tp", "promp"], seed=3)
    n = sum(get_task(t).n_positions * get_task(t).n_demos for t in ("cuppile", "signature")) * 2 * 2
    assert len(full) == len(set(full)) == n and all(s.seed == 3 for s in full)
    few = get_task("signature").n_positions
    part = plan_sweep(["cuppile", "signature"], ["tp"], ["test1"], positions=[1, few + 1], demos=[1])
    assert {(s.task, s.position) for s in part} == {("cuppile", 1), ("cuppile", few + 1), ("signature", 1)}
    with pytest.raises(protocol.EpisodeSpecError, match="every task"):
        plan_sweep(["signature"], ["tp"], positions=[few + 1])


def test_two_sweeps_cannot_write_one_file(tmp_path):
    run_sweep(_specs(n_demos=1), tmp_path, workers=1, progress=False, episode_fn=fake_episode)
    with sweep.FolderLock(tmp_path):  # another sweep holds the folder
        for fresh in (False, True):
            with pytest.raises(sweep.SweepLockedError, match=f"another sweep \\(process {os.getpid()}\\)"):
                run_sweep(_specs(n_demos=1), tmp_path, workers=1, progress=False, episode_fn=fake_episode,
                          fresh=fresh)
        assert len(load_results(tmp_path / "results.jsonl")) == 4  # --fresh deleted nothing
    with sweep.ResultsWriter(tmp_path / "results.jsonl"):  # an older sweep that locks the file only
        with pytest.raises(sweep.SweepError, match="another sweep"):
            run_sweep(_specs(n_demos=1), tmp_path, workers=1, progress=False, episode_fn=fake_episode)
    assert len(run_sweep(_specs(n_demos=1), tmp_path, workers=1, progress=False, episode_fn=fake_episode)) == 4


def test_duplicate_specs_run_once(tmp_path):
    specs = _specs(n_demos=1)
    res = run_sweep(specs + specs, tmp_path, workers=1, progress=False, episode_fn=fake_episode)
    assert len(res) == 2 * len(specs)  # one result per spec asked, the same object twice
    assert len((tmp_path / "results.jsonl").read_text().splitlines()) == len(specs)


@pytest.mark.slow
def test_real_episodes_identical_on_one_and_two_workers(tmp_path, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    specs = plan_sweep(["cuppile"], ["tp", "promp"], ["test2"], positions=[1], demos=[3], seed=1)
    one = run_sweep(specs, tmp_path / "one", workers=1, progress=False)
    two = run_sweep(specs, tmp_path / "two", workers=2, progress=False)
    assert len(one) == 2 and all(r["sim_time_s"] > 1.0 and r["failure"] is None for r in one)
    assert _strip(one) == _strip(two)
