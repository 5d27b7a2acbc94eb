"""The SB3 check leaves nothing behind: SB3's default logger would make /tmp/SB3-<time>."""

from __future__ import annotations

import tempfile
from pathlib import Path

from socialdrive.agents.hyperparams import TABLE_I
from socialdrive.runs.sb3_check import train_sb3
from tests.envs import FAST_ENV


def test_sb3_training_makes_no_log_folder(tmp_path, monkeypatch):
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))  # where SB3's default logger writes
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    hp = TABLE_I.replace(hidden=(8,), learning_starts=10, buffer_size=200)
    model = train_sb3(tmp_path / "runs", seed=0, episodes=2, hp=hp, env_config=FAST_ENV,
                      num_envs=2)
    assert Path(model).is_file()
    assert [p.name for p in tmp.iterdir() if p.name.startswith("SB3-")] == []
