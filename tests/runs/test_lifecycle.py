"""The run lifecycle: Ctrl-C stops `train` and `reproduce` cleanly and leaves every run
resumable; one writer per run folder (an OS lock held for the run's life)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from socialdrive.agents.persistence import load_payload
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.job import EvalSettings, evaluate_run
from socialdrive.runs.run import Run
from socialdrive.runs.train import TrainSettings, train
from tests.envs import FAST_ENV

CLI = [sys.executable, "-m", "socialdrive.cli"]
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}


def _start(cmd):
    """A command in its own process group, as a terminal runs it (Ctrl-C reaches the group)."""
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=ENV, start_new_session=True)


def _wait_for(cond, what, timeout=240.0):  # generous: a loaded 2-core machine starts slowly
    deadline = time.time() + timeout
    while time.time() < deadline:
        if cond():
            return
        time.sleep(0.05)
    pytest.fail(f"no {what} within {timeout} s")


def _kill_group(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def _status(files):
    return files.read_manifest()["status"] if files.manifest.exists() else None


def _ckpt_episodes(files):
    return int(load_payload(files.checkpoint)["extra"]["episodes"])


def test_ctrl_c_stops_train_with_a_checkpoint_and_resume_continues(tmp_path):
    out = tmp_path / "runs"
    def cmd(episodes, *extra):
        return CLI + ["train", "--method", "DQN", "--episodes", str(episodes),
                      "--checkpoint-every", "4", "--out", str(out), "--config",
                      json.dumps(FAST_ENV), *extra]

    files = RunFiles(out, "DQN", 0)
    proc = _start(cmd(400))
    try:
        _wait_for(lambda: files.checkpoint.exists() and _ckpt_episodes(files) >= 8,
                  "checkpoint at 8 episodes")
        os.killpg(proc.pid, signal.SIGINT)
        t0 = time.time()
        _, err = proc.communicate(timeout=15)
        took = time.time() - t0
    finally:
        _kill_group(proc)
    assert proc.returncode == 130, err
    assert took < 10
    assert "interrupted: " in err and "--resume" in err and "Traceback" not in err, err
    m = files.read_manifest()
    assert m["status"] == "stopped" and m["stopped_by"] == "SIGINT"  # not "running"
    k = _ckpt_episodes(files)  # the episodes finished when it stopped, all of them logged
    before = files.read_episodes()
    assert 8 <= k == len(before) == m["episodes"] < 400
    assert [int(r["episode"]) for r in before] == list(range(k))
    done = subprocess.run(cmd(k + 8, "--resume"), capture_output=True, text=True, timeout=120,
                          env=ENV)
    assert done.returncode == 0, done.stderr
    after = files.read_episodes()
    assert after[:k] == before and len(after) == k + 8  # continued, not restarted
    assert [int(r["episode"]) for r in after] == list(range(k + 8))
    assert int(after[k]["env_steps"]) > int(before[-1]["env_steps"])
    assert files.read_manifest()["status"] == "done"


#: loaded by the job processes (PYTHONPATH): after its first checkpoint a run waits until the
#: test creates the release file, so Ctrl-C lands while both runs are running however slowly a
#: loaded machine gets to press it (without it, a run finished first under two suites at once)
HOLD_AFTER_FIRST_CHECKPOINT = """
import os, time
release = os.environ.get("SOCIALDRIVE_TEST_RELEASE")
if release:
    import socialdrive.runs.train as train_module

    write = train_module._checkpoint

    def checkpoint_then_wait(*args, **kwargs):
        write(*args, **kwargs)
        deadline = time.monotonic() + 600  # a guard: the test releases it within seconds
        while not os.path.exists(release) and time.monotonic() < deadline:
            time.sleep(0.05)  # a Ctrl-C here sets the stop flag: the next step stops the run

    train_module._checkpoint = checkpoint_then_wait
"""


def test_ctrl_c_twice_stops_reproduce_within_seconds_and_a_rerun_continues(tmp_path):
    """Three runs, two at a time: after Ctrl-C the queued one never starts, the running ones stop
    with a checkpoint; a second Ctrl-C does not hang it; the same command then finishes."""
    runs = tmp_path / "runs"
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(HOLD_AFTER_FIRST_CHECKPOINT)
    release = tmp_path / "release"
    env = {**ENV, "SOCIALDRIVE_TEST_RELEASE": str(release),
           "PYTHONPATH": os.pathsep.join(p for p in (str(hook), ENV.get("PYTHONPATH")) if p)}
    # a first checkpoint at 40 episodes (after the first updates: learning starts at 200
    # transitions, about episode 32); the runs wait there (the hook) until the Ctrl-C has
    # landed; 64: the checkpoint holds 40-47 episodes (8 envs end episodes together) and the
    # step after the release up to 8 more, so a stopped run cannot reach its end
    cmd = CLI + ["reproduce", "--quick", "--train-episodes", "64", "--checkpoint-every", "40",
                 "--eval-episodes", "10", "--methods", "DQN,Double DQN,Dueling DQN", "--no-sb3",
                 "--no-highway-check", "--update", "torch",  # (no JAX compile in 3 processes)
                 "--jobs", "2", "--out", str(tmp_path), "--config", json.dumps(FAST_ENV)]
    first, second, queued = (RunFiles(runs, m, 0) for m in ("DQN", "Double DQN", "Dueling DQN"))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True)
    try:
        _wait_for(lambda: _status(first) == "running" and _status(second) == "running",
                  "two runs training")
        # an episode log to keep: both runs' first checkpoints (every 40 episodes); each run
        # then waits (the hook) until the release below
        _wait_for(lambda: first.checkpoint.exists() and second.checkpoint.exists(),
                  "the first checkpoints")
        os.killpg(proc.pid, signal.SIGINT)
        t0 = time.time()
        time.sleep(0.3)
        os.killpg(proc.pid, signal.SIGINT)  # impatient: a second Ctrl-C must not deadlock it
        release.touch()
        _, err = proc.communicate(timeout=90)  # a deadlock (a second Ctrl-C) never ends
        took = time.time() - t0
    finally:
        _kill_group(proc)
    assert proc.returncode == 130, err
    # stopped, not finished: each run had episodes left when released (the status below);
    # (15-17 s measured with two suites at once on 2 cores: a deadline would be about load)
    assert took < 60
    assert "interrupted: " in err and "rerun the same command" in err, err
    assert "Traceback" not in err, err
    assert _status(first) == "stopped" and _status(second) == "stopped"
    assert first.read_manifest()["settings"]["checkpoint_every"] == 40  # --checkpoint-every
    assert not queued.manifest.exists()  # the queued run was not started
    kept = {}
    for files in (first, second):
        k = _ckpt_episodes(files)
        assert len(files.read_episodes()) == k == files.read_manifest()["episodes"]
        kept[files.dir] = files.read_episodes()
    assert any(kept.values()), "no episode finished before Ctrl-C"
    # the same command (in one process, to keep the test short: --jobs is not a run setting)
    again = cmd[: cmd.index("--jobs") + 1] + ["1"] + cmd[cmd.index("--jobs") + 2:]
    done = subprocess.run(again, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    for files in (first, second, queued):
        assert files.read_manifest()["status"] == "done"
        rows = files.read_episodes()
        assert len(rows) == 64 and rows[: len(kept.get(files.dir, []))] == kept.get(files.dir,
                                                                                     [])
    assert (tmp_path / "table2.csv").is_file()


#: loaded by the first writer (PYTHONPATH): each gradient update waits 20 ms first, so that the
#: run holds its folder for the test's length without taking a core from the other tests
SLOW_UPDATES = """
import os, time
if os.environ.get("SOCIALDRIVE_TEST_SLOW"):
    from socialdrive.agents.dqn import DQNAgent

    update = DQNAgent.update

    def update_slowly(self, *args, **kwargs):
        time.sleep(0.02)
        return update(self, *args, **kwargs)

    DQNAgent.update = update_slowly
"""


def test_a_second_writer_of_a_run_folder_is_refused_and_the_first_keeps_its_files(tmp_path):
    s = TrainSettings("DQN", episodes=3000, num_envs=2, checkpoint_every=1000,
                      env_config=FAST_ENV)
    files = RunFiles(tmp_path, "DQN", 0)
    cmd = CLI + ["train", "--method", "DQN", "--episodes", "3000", "--num-envs", "2",
                 "--checkpoint-every", "1000", "--out", str(tmp_path), "--config",
                 json.dumps(FAST_ENV), "--update", "torch"]  # as `s`
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(SLOW_UPDATES)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env={
                                **ENV, "SOCIALDRIVE_TEST_SLOW": "1", "PYTHONPATH": os.pathsep.join(
                                    p for p in (str(hook), ENV.get("PYTHONPATH")) if p)})
    try:
        _wait_for(lambda: _status(files) == "running", "first writer training")
        manifest = files.manifest.read_text()
        # seconds later, before the first's first checkpoint (the old guard looked only for it)
        with pytest.raises(ValueError, match=f"{files.dir} is in use: another process "
                                             f"\\(pid {proc.pid}\\)"):
            train(s, tmp_path, resume=True, progress=False, max_transitions=50)
        second = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=ENV)
        assert second.returncode == 2, second.stderr
        assert f"error: {files.dir} is in use" in second.stderr
        assert files.manifest.read_text() == manifest  # untouched by either attempt
        assert not files.checkpoint.exists()
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        _kill_group(proc)
    assert proc.returncode == 130, err
    rows = files.read_episodes()  # one writer's log: episodes 0..k-1, steps increasing
    assert [int(r["episode"]) for r in rows] == list(range(len(rows)))
    steps = [int(r["env_steps"]) for r in rows]
    assert steps == sorted(steps) and _ckpt_episodes(files) == len(rows)
    assert len(list(files.tensorboard.glob("events.out.tfevents.*"))) == 1
    assert not files.lock_file.exists()  # released and removed at exit
    # the folder is free again: the run resumes
    train(s, tmp_path, resume=True, progress=False, max_transitions=20)


def _hold_lock(out, method):
    """Another process holding a run folder's lock until its stdin closes."""
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys
        from socialdrive.runs.folder import RunFiles
        with RunFiles({str(out)!r}, {method!r}, 0).lock():
            print("locked", flush=True)
            sys.stdin.read()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=ENV)
    assert holder.stdout.readline().strip() == "locked"
    return holder


def test_an_sb3_run_does_not_write_into_a_run_folder_another_process_holds(tmp_path):
    from socialdrive.runs.sb3_check import METHOD, train_sb3

    holder = _hold_lock(tmp_path, METHOD)
    try:
        with pytest.raises(ValueError, match="sb3-dqn/seed0 is in use"):
            train_sb3(tmp_path, 0, 4, env_config=FAST_ENV, num_envs=2)
        assert not RunFiles(tmp_path, METHOD, 0).sb3_model.exists()
    finally:
        holder.communicate("", timeout=30)


def test_an_evaluation_does_not_write_into_a_run_folder_another_process_holds(tmp_path):
    s = TrainSettings("DQN", episodes=4, num_envs=2, checkpoint_every=2, env_config=FAST_ENV,
                      tensorboard=False)
    files = train(s, tmp_path, progress=False).files
    ev = EvalSettings(episodes=4, num_envs=2, env_config=FAST_ENV)
    holder = _hold_lock(tmp_path, "DQN")
    try:
        with pytest.raises(ValueError, match="is in use"):
            evaluate_run(Run(files, "DQN"), ev)
        assert not list(files.dir.glob("eval_*.json"))
    finally:
        holder.communicate("", timeout=30)
    assert evaluate_run(Run(files, "DQN"), ev)["summary"]["episodes"] == 4  # free again


def test_a_failing_job_stops_the_running_ones_and_its_error_is_raised():
    from socialdrive.runs.executors import run_jobs
    from tests.runs.jobs import fails_with_bad_input, sleeps

    t0 = time.time()
    with pytest.raises(ValueError, match="bad input in job 1"):
        run_jobs([sleeps, fails_with_bad_input, sleeps], n_procs=2)
    assert time.time() - t0 < 60  # not waiting for the sleeping job (120 s)


def test_a_job_process_starts_without_the_learning_stack():
    """A job process (and a Ray worker) imports the executor's module before its job; the
    module and the run-folder readers it needs import neither torch nor JAX nor the simulator,
    so that a job pays for what it runs (the jobs' own modules import the rest)."""
    code = ("import sys, socialdrive.runs.executors, socialdrive.runs.lifecycle; "
            "print(sorted(m for m in ('torch', 'jax', 'highway_env', 'socialdrive.sim.batch', "
            "'socialdrive.runs.train', 'socialdrive.runs.evaluate') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, env=ENV)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_a_failed_job_is_named_by_its_method_and_seed():
    """The executors' message names a training job by its run (method, seed), another job by its
    function."""
    from functools import partial

    from socialdrive.runs.executors import _describe
    from tests.runs.jobs import sleeps

    assert _describe(partial(sleeps, TrainSettings("Double DQN", seed=3))) == "Double DQN seed 3"
    assert _describe(partial(sleeps, 1.0)) == "sleeps"
    assert _describe(sleeps) == "sleeps"
