"""The Ray executor: the same jobs as Ray tasks give the same tables as the process
executor; a worker killed mid-run is retried and its run resumes from its checkpoint; a job that
raises is reported, not retried; Ctrl-C leaves the runs resumable; the CLI's refusals.

One local Ray for the module (its start costs seconds), in one pytest-xdist worker
(`xdist_group`, with `make test`'s `--dist loadgroup`)."""

import json
import os
import signal
import socket
import sys
import threading
import time
from contextlib import contextmanager
from functools import partial
from pathlib import Path

import pytest
import ray
import torch
from typer.testing import CliRunner

from socialdrive.agents.hyperparams import TABLE_I
from socialdrive.agents.persistence import load_payload
from socialdrive.cli import app
from socialdrive.runs import executors
from socialdrive.runs import train as train_module
from socialdrive.runs.executors import run_jobs
from socialdrive.runs.folder import RunFiles
from socialdrive.runs.job import EvalSettings, run_job
from socialdrive.runs.train import Interrupted, TrainSettings
from socialdrive.studies.learners.reproduce import ReproduceSettings, reproduce
from tests.envs import FAST_ENV
from tests.runs.jobs import (
    always_dies,
    busy,
    dies_once_after_its_first_checkpoint,
    raises_bad_input,
    sleeps_in_c,
)

pytestmark = pytest.mark.xdist_group("ray")

ROOT = Path(__file__).resolve().parents[2]
# early learning, so that the policy has had gradient updates before and after a resume
HP = TABLE_I.replace(learning_starts=10, batch_size=8)


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray of 2 CPUs, started by the executor's own code; its workers can import this
    module (the jobs below are its functions), so the repository root is on their path."""
    saved = {k: os.environ.get(k) for k in ("PYTHONPATH", "RAY_worker_niceness")}
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), saved["PYTHONPATH"]) if p)
    # Ray starts its workers at niceness 15; beside the other pytest workers (niceness 0) on 2
    # cores they would get a sliver of the CPU, and this module took 8x its time alone
    os.environ["RAY_worker_niceness"] = "0"
    try:
        assert executors._start_ray(ray, None, 2)
    finally:
        for k, v in saved.items():
            if v is None:
                del os.environ[k]
            else:
                os.environ[k] = v
    yield ray
    ray.shutdown()


def _same_policy(a: Path, b: Path) -> bool:
    """The policies' tensors are equal (the files' bytes are not: torch.save names its zip
    records after the temporary file's random name and writes a serialization id)."""
    pa, pb = (_leaves(load_payload(p)["policy"]) for p in (a, b))
    return pa.keys() == pb.keys() and all(torch.equal(pa[k], pb[k]) for k in pa)


def _leaves(tree, prefix: str = "") -> dict:
    if isinstance(tree, dict):
        return {k: v for key, sub in tree.items() for k, v in _leaves(sub, f"{prefix}/{key}").items()}
    return {prefix: tree}


def _evaluations(runs: Path) -> dict[str, dict]:
    return {str(p.relative_to(runs)): json.loads(p.read_text())["summary"]
            for p in sorted(runs.glob("*/seed*/eval_*.json"))}


def test_a_tiny_protocol_through_ray_gives_the_process_executors_tables(
        tmp_path, local_ray, intent_model_path):
    def settings(out):
        # DQN-YI (the intention model's path), SB3's check and the highway-env check: one job of
        # each kind the protocol hands to Ray
        return ReproduceSettings(out=out, methods=("DQN-YI",), seeds=1, train_episodes=3,
                                 eval_episodes=4, eval_num_envs=2, jobs=1, checkpoint_every=2,
                                 model=str(intent_model_path), env_config=FAST_ENV, cases=False)

    # --jobs 1: the process executor runs the jobs in this process (spawning job processes
    # costs seconds of imports each; tests/runs/test_lifecycle.py runs them)
    reproduce(settings(tmp_path / "process"), log=lambda *_: None)
    lines = []
    reproduce(settings(tmp_path / "ray"), log=lines.append, executor="ray")
    assert "as Ray tasks" in lines[0]
    a, b = tmp_path / "process", tmp_path / "ray"
    assert (a / "table2.csv").read_bytes() == (b / "table2.csv").read_bytes()
    # table2.md after its header (the command, the wall times)
    assert ((a / "table2.md").read_text().splitlines()[5:]
            == (b / "table2.md").read_text().splitlines()[5:])
    evals = _evaluations(a / "runs")
    assert len(evals) == 2 + 1  # DQN-YI, SB3 DQN on batch; the highway-env check's one
    assert evals == _evaluations(b / "runs")
    for run in ("dqn-yi/seed0",):
        assert _same_policy(a / "runs" / run / "policy.pt", b / "runs" / run / "policy.pt")


def _without_wall_times(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


class _Died(BaseException):
    """Stands for a SIGKILL in this process: nothing after it is written."""


def _settings() -> tuple[TrainSettings, EvalSettings]:
    return (TrainSettings("DQN", seed=3, episodes=12, num_envs=2, checkpoint_every=4,
                          env_config=FAST_ENV, tensorboard=False, hp=HP),
            EvalSettings(episodes=10, num_envs=5, env_config=FAST_ENV))


def test_a_worker_killed_mid_run_is_retried_and_resumes_from_its_checkpoint(
        tmp_path, local_ray, monkeypatch):
    ts, ev = _settings()
    marker = tmp_path / "killed.json"
    job = partial(dies_once_after_its_first_checkpoint, str(marker),
                  partial(run_job, ts, str(tmp_path / "ray"), ev))
    [result] = run_jobs([job], 2, executor="ray")
    killed = json.loads(marker.read_text())
    assert 4 <= killed["episodes"] < 12 and result["pid"] != killed["pid"]
    files = RunFiles(tmp_path / "ray", "DQN", 3)
    assert files.read_manifest()["status"] == "done"
    # the reference: the same run stopped dead after its first checkpoint, here, then resumed
    write = train_module._checkpoint

    def checkpoint_then_die(agent, files, rows, wall):
        write(agent, files, rows, wall)
        raise _Died

    monkeypatch.setattr(train_module, "_checkpoint", checkpoint_then_die)
    with pytest.raises(_Died):
        run_job(ts, str(tmp_path / "here"), ev)
    ref = RunFiles(tmp_path / "here", "DQN", 3)
    assert int(load_payload(ref.checkpoint)["extra"]["episodes"]) == killed["episodes"]
    assert ref.read_manifest()["status"] == "running"  # as the killed worker left it
    monkeypatch.setattr(train_module, "_checkpoint", write)
    again = run_job(ts, str(tmp_path / "here"), ev)
    assert _same_policy(files.policy, ref.policy)
    assert _without_wall_times(files.read_episodes()) == _without_wall_times(ref.read_episodes())
    assert result["eval"]["summary"] == again["eval"]["summary"]


def test_a_job_that_raises_is_reported_not_retried_and_stops_the_others(tmp_path, local_ray):
    counter = tmp_path / "tries"
    t0 = time.monotonic()
    with pytest.raises(ValueError, match="bad input in a Ray task"):
        run_jobs([busy, partial(raises_bad_input, str(counter)), busy], 2, executor="ray")
    assert counter.read_text() == "x"  # one try
    # the busy job (600 s) was stopped, the queued one not started (room for a loaded machine:
    # 149 s were seen at a load of 6 on 2 cores)
    assert time.monotonic() - t0 < 240


def test_a_job_whose_worker_dies_on_every_try_is_reported_as_the_process_executor_does(
        local_ray, monkeypatch):
    monkeypatch.setattr(executors, "RAY_MAX_RETRIES", 1)  # each try costs a worker's start
    with pytest.raises(ChildProcessError, match="job 1 of 1 \\(always_dies\\) died 2 times "
                                                "\\(Ray ran it again 1 times.*rerun the same "
                                                "command to resume it"):
        run_jobs([always_dies], 2, executor="ray")


#: a guard only: the tests wait for an event (a file a job writes), however long a loaded
#: machine takes to get there; past this they fail saying which event never came
GUARD_S = 900.0


@contextmanager
def _ctrl_c_when(cond, what: str, guard_s: float = GUARD_S):
    """Ctrl-C (SIGINT to this process) as soon as `cond()` holds; `pressed["at"]` is when.
    Only past `guard_s` is it pressed without `cond` (to end the run), and the test fails
    naming `what` (the block's own exception, e.g. `pytest.raises`'s, goes inside it).
    Nothing is pressed once the block is left."""
    pressed: dict[str, float] = {}
    left, lock = threading.Event(), threading.Lock()

    def wait_then_sigint():
        deadline = time.monotonic() + guard_s
        while not left.wait(0.05):
            reached = cond()
            if reached or time.monotonic() > deadline:
                with lock:
                    if not left.is_set():
                        pressed.update(at=time.monotonic(), reached=reached)
                        os.kill(os.getpid(), signal.SIGINT)
                return

    thread = threading.Thread(target=wait_then_sigint, daemon=True)
    thread.start()
    try:
        yield pressed
    finally:
        with lock:
            left.set()
        thread.join()
    if not pressed.get("reached"):
        pytest.fail(f"{what}: not within the {guard_s:g} s guard (Ctrl-C pressed without it)")


def test_after_ctrl_c_a_task_that_does_not_stop_is_killed_after_the_grace_period(
        tmp_path, local_ray):
    started = tmp_path / "started"
    with _ctrl_c_when(started.exists, "the task's start") as pressed, \
            pytest.raises(Interrupted, match="0 of 1 jobs finished"):
        run_jobs([partial(sleeps_in_c, str(started))], 2, executor="ray", grace_s=1.0)
    # after the Ctrl-C: the 1-s grace, then the kill; far less than the task's 300 s
    assert time.monotonic() - pressed["at"] < 120
    _wait_until_gone(int(started.read_text()), timeout=30.0)  # its worker was killed


def _wait_until_gone(pid: int, timeout: float = 15.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    pytest.fail(f"process {pid} still runs {timeout} s after it was to be killed")


def test_ctrl_c_stops_the_running_tasks_with_a_checkpoint_and_the_queued_never_start(
        tmp_path, local_ray):
    def settings(method):
        return TrainSettings(method, episodes=3000, num_envs=2, checkpoint_every=4,
                             env_config=FAST_ENV, tensorboard=False)

    methods = ("DQN", "Double DQN", "Dueling DQN")  # 2 CPUs: the third is queued
    jobs = [partial(run_job, settings(m), str(tmp_path), None) for m in methods]
    first, second, queued = (RunFiles(tmp_path, m, 0) for m in methods)

    # Ctrl-C once both running runs have written their first checkpoint (episode 4), however
    # long a loaded machine takes to start Ray, its workers and the runs
    both = lambda: first.checkpoint.exists() and second.checkpoint.exists()  # noqa: E731
    with _ctrl_c_when(both, "the running runs' first checkpoints") as pressed, \
            pytest.raises(Interrupted, match="0 of 3 jobs finished"):
        run_jobs(jobs, 2, executor="ray")
    # stopped at their next step: far less than the rest of 3000 episodes
    assert time.monotonic() - pressed["at"] < 240
    for files in (first, second):  # stopped cleanly: a checkpoint of every logged episode
        m = files.read_manifest()
        assert m["status"] == "stopped" and m["stopped_by"] == "SIGINT"
        k = int(load_payload(files.checkpoint)["extra"]["episodes"])
        assert 4 <= k == len(files.read_episodes()) == m["episodes"] < 3000
    assert not queued.manifest.exists()


runner = CliRunner()
REPRODUCE = ["reproduce", "--quick", "--methods", "DQN", "--no-sb3"]


@pytest.mark.parametrize("args,needle", [
    (["--address", "127.0.0.1:6379"], "only with --executor ray"),
    (["--executor", "process", "--address", "auto"], "only with --executor ray"),
    (["--executor", "spark"], "unknown executor 'spark'"),
    (["--executor", "ray", "--address", "127.0.0.1:1"], "--address 127.0.0.1:1: no Ray there"),
])
def test_the_cli_refuses_an_unknown_executor_and_an_address_without_ray(tmp_path, args, needle):
    r = runner.invoke(app, REPRODUCE + args + ["--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert needle in r.output and not (tmp_path / "o").exists()


def test_the_cli_names_the_install_command_when_ray_is_missing(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    r = runner.invoke(app, REPRODUCE + ["--executor", "ray", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert "Ray is not installed" in r.output and "pip install 'ray>=2.40,<3'" in r.output
    assert not (tmp_path / "o").exists()


QUICK_RAY = REPRODUCE + ["--no-highway-check", "--executor", "ray"]


class _NotRay:
    """A TCP server on 127.0.0.1 that accepts connections and never answers (a service that
    is not Ray): its `address` (host:port) and the connections it `held`."""

    def __init__(self, address: str, held: list) -> None:
        self.address, self.held = address, held


@pytest.fixture
def not_ray():
    """A TCP server that accepts and says nothing (gRPC gives up on it after its ~20-s connect
    timeout)."""
    yield from _silent_server(b"")


def _silent_server(preface: bytes):
    server = socket.create_server(("127.0.0.1", 0))
    server.settimeout(0.1)
    held, stop = [], threading.Event()

    def accept():  # never dies: a peer gone before its accept or its preface is skipped
        while not stop.is_set():
            try:
                conn = server.accept()[0]
            except OSError:  # the 0.1-s timeout, or a connection aborted in the queue
                continue
            held.append(conn)
            if preface:
                try:
                    conn.sendall(preface)
                except OSError:  # the check's TCP probe closes at once
                    pass

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    yield _NotRay(f"127.0.0.1:{server.getsockname()[1]}", held)
    stop.set()
    thread.join()
    for conn in held:
        conn.close()
    server.close()


def _invoke_within(args: list[str], timeout: float):
    """The CLI in a thread, waited for at most `timeout` s (a command that hangs fails the
    test instead of holding it)."""
    done: dict = {}
    thread = threading.Thread(target=lambda: done.update(r=runner.invoke(app, args)),
                              daemon=True)
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        pytest.fail(f"socialdrive {' '.join(args)}: still running after {timeout:g} s")
    return done["r"]


def test_an_address_where_something_else_than_ray_listens_is_refused_within_seconds(
        tmp_path, not_ray, monkeypatch):
    """`ray.init` would retry such an address for many minutes, deaf to Ctrl-C; it is refused
    after a bounded connect and one bounded call of Ray's protocol (here 1 s), in one `error:`
    line, exit 2."""
    monkeypatch.setattr(executors, "RAY_PROBE_S", 1.0, raising=False)  # (none before the check)
    address = not_ray.address
    t0 = time.monotonic()
    r = _invoke_within(QUICK_RAY + ["--address", address, "--out", str(tmp_path / "o")], 120)
    assert time.monotonic() - t0 < 30
    assert r.exit_code == 2 and isinstance(r.exception, SystemExit), r.output
    assert r.output.splitlines() == [
        f"error: --address {address}: a server listens there but it is not a Ray head (no "
        "answer to Ray's protocol within 1 s); start one with `ray start --head` and give the "
        "address it prints"]
    assert not (tmp_path / "o").exists()


def test_a_ray_head_passes_the_address_check(local_ray):
    executors._check_reachable(ray.get_runtime_context().gcs_address)


def test_ctrl_c_during_rays_start_stops_the_command_at_once(tmp_path, monkeypatch):
    """A Ray that takes long to start (as a cluster slow to answer; the start here waits in
    Python, as `ray.init`'s own loops do): Ctrl-C stops the command there, exit 130, nothing
    ran, and the half-started Ray is shut down."""
    starting, shutdowns = threading.Event(), []

    def slow_start(*args, **kwargs):
        starting.set()
        time.sleep(60)  # far more than the wait below
        raise RuntimeError("Ray's start was not interrupted")

    monkeypatch.setattr(ray, "is_initialized", lambda: False)  # a Ray of this module's
    monkeypatch.setattr(ray, "init", slow_start)
    monkeypatch.setattr(ray, "shutdown", lambda: shutdowns.append(1))
    with _ctrl_c_when(starting.is_set, "Ray's start") as pressed:
        r = runner.invoke(app, QUICK_RAY + ["--out", str(tmp_path / "o")])
    assert time.monotonic() - pressed["at"] < 10
    assert r.exit_code == 130, r.output
    assert "interrupted: 0 of 1 jobs finished" in r.output and shutdowns, r.output
