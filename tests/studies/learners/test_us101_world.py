"""The `us101` world is the one its pre-registration fixed (docs/studies/us101.md): the preset
as `make_config` gives it equals the JSON the pre-registration committed, key by key. A change to
the preset fails here until the change is written into that page as a deviation (and the JSON
there with it)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from socialdrive.sim.config import make_config

PAGE = Path(__file__).resolve().parents[3] / "docs" / "studies" / "us101.md"


def _fixed_world() -> dict:
    text = PAGE.read_text()
    after = text.split("The world as fixed", 1)[1]
    block = re.search(r"```json\n(.*?)\n```", after, re.S)
    assert block, f"{PAGE}: no ```json block after 'The world as fixed'"
    return json.loads(block.group(1))


def test_the_us101_preset_is_the_preregistered_world():
    fixed = _fixed_world()
    now = json.loads(json.dumps(make_config({"preset": "us101"}), default=str))
    changed = sorted(k for k in set(fixed) | set(now) if fixed.get(k) != now.get(k))
    assert not changed, f"the us101 preset differs from its pre-registration in {changed}"
    assert fixed["preset"] == "us101" and fixed["tv_count"] == 8  # (the block is the world)
