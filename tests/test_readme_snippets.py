"""The README's Python snippets run as written, one after the other in one namespace (the
episodes of `socialdrive.score` cut down to keep the suite fast)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_python_snippets_run():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 3
    namespace: dict = {}
    for code in blocks:
        code = code.replace("episodes=1000", "episodes=20, num_envs=4")  # the suite's budget
        code = code.replace("make_vec(1024", "make_vec(16")
        exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102
    assert namespace["summary"]["episodes"] == 20
    assert namespace["summary"]["success_rate"] == 0.0  # IDLE forever never changes lanes
