"""User code cannot take a sweep with it: crashes, sys.exit, hangs, signals, parent death (fake episodes)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_sweep import _specs, fake_episode

from scenarios import sweep
from scenarios.sweep import isolation as isolation
from scenarios.sweep import load_results, run_sweep

HERE = Path(__file__).resolve().parent

#: Misbehaviour of the one bad episode (demo 2, Test 2) of the method of that name.
FAULTS = {
    "exit": "method process died (exit code 1)",
    "sysexit": "method raised SystemExit(3)",
    "kbint": "method raised KeyboardInterrupt()",
    "sleep": "timeout after 5 s",
}


def faulty_episode(task, position, demo, method, protocol_name, seed):
    """:func:`test_sweep.fake_episode`, except that method ``exit`` / ``sysexit`` / ``kbint`` / ``sleep``
    misbehaves on demonstration 2 under Test 2."""
    if demo == 2 and protocol_name == "test2":
        if method == "exit":
            os._exit(1)
        if method == "sysexit":
            sys.exit(3)
        if method == "kbint":
            raise KeyboardInterrupt
        if method == "sleep":
            time.sleep(3600)
    return fake_episode(task, position, demo, method, protocol_name, seed)


def pid_episode(task, position, demo, method, protocol_name, seed):
    """Reports the process that ran it; with ``PID_DIR`` set, leaves its pid there and sleeps."""
    pid_dir = os.environ.get("PID_DIR")
    if pid_dir:
        Path(pid_dir, str(os.getpid())).write_text("")
        time.sleep(3600)
    return {"pid": os.getpid(), "success": True, "failure": None}


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting for its reaper counts as gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("fault", ["exit", "sysexit", "sleep"])
def test_a_bad_episode_is_a_failure_record_and_the_sweep_finishes(tmp_path, fault, workers):
    specs = _specs(n_demos=3, methods=("tp", fault))
    assert len(specs) == 12
    t0 = time.monotonic()
    timeout = 5.0 if fault == "sleep" else 120.0  # the episode's own time: a worker's start-up does not count
    res = run_sweep(specs, tmp_path, workers=workers, progress=False, episode_fn=faulty_episode,
                    episode_timeout=timeout)
    elapsed = time.monotonic() - t0
    assert len(res) == 12 == len(load_results(tmp_path / "results.jsonl"))
    bad = [r for r in res if r["failure"] is not None]
    assert [(r["method"], r["demo"], r["protocol"]) for r in bad] == [(fault, 2, "test2")]
    assert bad[0]["failure"] == FAULTS[fault] and bad[0]["success"] is False
    assert bad[0]["rmse_m"] is None and bad[0]["video"] is None and bad[0]["episode_seed"] is not None
    if fault == "sleep":
        assert elapsed < 600.0, elapsed  # the hung episode (an hour's sleep) was cut, whatever the machine's load


def test_keyboard_interrupt_raised_by_a_method_is_its_failure(tmp_path):
    res = run_sweep(_specs(n_demos=2, methods=("kbint",)), tmp_path, workers=1, progress=False,
                    episode_fn=faulty_episode)
    assert [r["failure"] for r in res if r["failure"]] == [FAULTS["kbint"]]


def test_resume_after_a_crash_does_not_run_the_crashed_episode_again(tmp_path, monkeypatch):
    specs = _specs(n_demos=2, methods=("exit",))
    run_sweep(specs, tmp_path, workers=1, progress=False, episode_fn=faulty_episode)
    log = tmp_path / "calls.log"
    monkeypatch.setenv("SWEEP_CALL_LOG", str(log))
    again = run_sweep(specs, tmp_path, workers=1, progress=False, episode_fn=faulty_episode)
    assert not log.exists()  # nothing ran: the crash is a recorded result
    assert sum(r["failure"] == FAULTS["exit"] for r in again) == 1


def test_workers_are_capped_at_the_cores_and_say_so(tmp_path, capsys):
    specs = _specs(n_demos=2, methods=("tp",))
    res = run_sweep(specs, tmp_path, workers=1000, progress=False, episode_fn=pid_episode)
    err = capsys.readouterr().err.strip().splitlines()
    n = min(sweep.available_cores(), len(specs))
    assert err == [f"tpinfer-sim: --workers 1000 capped to {n} ({sweep.available_cores()} core(s) available, "
                   f"{len(specs)} episode(s) to run)"]
    assert len({r["pid"] for r in res}) <= n and os.getpid() not in {r["pid"] for r in res}


def test_an_episode_fn_that_cannot_go_to_a_child_is_a_sweep_error(tmp_path):
    with pytest.raises(sweep.SweepError, match="module-level function"):
        run_sweep(_specs(n_demos=1), tmp_path, progress=False, episode_fn=lambda *a: {})
    with pytest.raises(sweep.SweepError, match="episode-timeout"):
        run_sweep(_specs(n_demos=1), tmp_path, progress=False, episode_fn=fake_episode, episode_timeout=-1)


def test_in_process_mode_runs_here_for_debuggers(tmp_path, monkeypatch):
    monkeypatch.setenv(isolation.IN_PROCESS_ENV, "1")
    res = run_sweep(_specs(n_demos=1), tmp_path, workers=2, progress=False, episode_fn=pid_episode)
    assert {r["pid"] for r in res} == {os.getpid()}


def test_signals_interrupt_raises_with_the_exit_code():
    with isolation.signals_interrupt():
        with pytest.raises(isolation.Interrupted) as exc:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
    assert exc.value.exit_code == 143 and exc.value.name == "SIGTERM"
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def _start_sweep(tmp_path: Path, pid_dir: Path) -> subprocess.Popen:
    """A sweep (2 workers, episodes that sleep) in a child Python, its workers' pids landing in ``pid_dir``."""
    code = (
        f"import sys; sys.path.insert(0, {str(HERE)!r})\n"
        "from test_isolation import pid_episode\nfrom test_sweep import _specs\n"
        "from scenarios.sweep import isolation\nfrom scenarios.sweep import run_sweep\n"
        "with isolation.signals_interrupt():\n"
        "    try:\n"
        f"        run_sweep(_specs(n_demos=2), {str(tmp_path / 'out')!r}, workers=2, progress=False,"
        " episode_fn=pid_episode)\n"
        "    except isolation.Interrupted as exc:\n"
        "        sys.exit(exc.exit_code)\n"
    )
    env = dict(os.environ, PID_DIR=str(pid_dir))
    return subprocess.Popen([sys.executable, "-c", code], env=env)


def _wait_for_pids(pid_dir: Path, n: int, proc: subprocess.Popen) -> list[int]:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        pids = [int(p.name) for p in pid_dir.iterdir()]
        if len(pids) >= n:
            return pids
        time.sleep(0.05)
    raise AssertionError(f"workers did not start (rc {proc.poll()})")


def _wait_gone(pids: list[int], seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.05)
    return [p for p in pids if _alive(p)]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.skipif(sweep.available_cores() < 2, reason="needs two worker processes")
@pytest.mark.parametrize("how", ["SIGKILL", "SIGTERM"])
def test_workers_end_with_their_parent(tmp_path, how):
    pid_dir = tmp_path / "pids"
    pid_dir.mkdir()
    proc = _start_sweep(tmp_path, pid_dir)
    try:
        pids = _wait_for_pids(pid_dir, 2, proc)
        proc.send_signal(getattr(signal, how))  # the parent only, not its process group
        rc = proc.wait(timeout=30)
        assert rc == (143 if how == "SIGTERM" else -9)
        assert _wait_gone(pids, 5.0) == []
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def record_episode(task, position, demo, method, protocol_name, seed):
    """An episode function that returns an EpisodeRecord (as protocol.run_episode will)."""
    from scenarios.episode.record import EpisodeRecord

    return EpisodeRecord(task, position, demo, method, protocol_name, seed, success=True, rmse_m=0.01)


def test_an_episode_record_result_is_written_as_its_json(tmp_path):
    res = run_sweep(_specs(n_demos=1, methods=("tp",)), tmp_path, workers=1, progress=False,
                    episode_fn=record_episode)
    assert [r["rmse_m"] for r in res] == [0.01, 0.01] and all(r["success"] and "video" in r for r in res)
