"""Every command the README (and docs/results.md) shows that writes under results/ is the
command that wrote the committed file there (its provenance: the `command:` line of a report,
protocol.json's `command`), so that running it as written regenerates the committed result
instead of overwriting it with something else. A README example that is not such a command must write
to a scratch folder."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: options that choose how a command runs, not what it writes (the same outputs either way)
HOW_IT_RUNS = {"--jobs": 1, "--max-runs": 1, "--executor": 1, "--address": 1,
               "--no-progress": 0, "--progress": 0}
OUTPUT_OPTIONS = ("--out", "--csv", "--frames", "--series")


def readme_commands(text: str) -> list[str]:
    """The `socialdrive ...` commands of the README: each line of a fenced block (continuation
    lines joined) and each inline code span."""
    found, block, pending = [], False, ""
    for line in text.splitlines():
        if line.strip().startswith("```"):
            block, pending = not block, ""
            continue
        if block:
            pending += line.rstrip()
            if pending.endswith("\\"):
                pending = pending[:-1] + " "
                continue
            if pending.strip().startswith("socialdrive "):
                found.append(pending.strip())
            pending = ""
    found += re.findall(r"(?<!`)`(socialdrive [^`]+)`", text)
    return found


def tokens(command: str) -> list[str]:
    """The words of a command; `# comments` and `[optional parts]` dropped."""
    words, depth = [], 0
    for w in shlex.split(command, comments=True):
        if w.startswith("[") and depth == 0:
            depth = 1
        if depth == 0:
            words.append(w)
        if depth and w.endswith("]"):
            depth = 0
    return words


def normal(words: list[str]) -> tuple[tuple[str, ...], tuple[tuple[str, str | None], ...]]:
    """(positional words, options in name order, each name's values in their order), without
    the options that only choose how the command runs."""
    pos, opts, i = [], [], 0
    while i < len(words):
        w = words[i]
        if w.startswith("--"):
            name, eq, value = w.partition("=")
            if eq:
                i += 1
            elif i + 1 < len(words) and not words[i + 1].startswith("--") and \
                    HOW_IT_RUNS.get(name, 1):
                value, i = words[i + 1], i + 2
            else:
                value, i = None, i + 1
            if name not in HOW_IT_RUNS:
                opts.append((name, value))
        else:
            pos.append(w)
            i += 1
    return tuple(pos), tuple(sorted(opts, key=lambda o: o[0]))


def outputs_under_results(words: list[str]) -> list[Path]:
    out = []
    for i, w in enumerate(words[:-1]):
        if w in OUTPUT_OPTIONS and Path(words[i + 1]).parts[:1] == ("results",):
            out.append(Path(words[i + 1]))
    return out


def recorded_commands(out: Path) -> list[str]:
    """The commands recorded by the committed files of `out` (a folder, or a file and the
    reports beside it)."""
    folder = ROOT / out
    files = sorted(folder.glob("*")) if folder.is_dir() else sorted(
        folder.parent.glob(f"{folder.stem}.*"))
    found = []
    for f in files:
        if f.name == "protocol.json":
            found.append(json.loads(f.read_text()).get("command") or "")
        elif f.suffix in (".md", ".txt"):
            found += [m.group(1) for m in re.finditer(
                r"^`?command: `?(socialdrive [^`\n]+?)`?\s*$", f.read_text(), re.M)]
    return found


#: the README and the page that lists every command behind results/ (the README links it)
PAGES = ("README.md", "docs/results.md")
COMMANDS = [c for page in PAGES for c in readme_commands((ROOT / page).read_text())
            if outputs_under_results(tokens(c))]


def test_the_readme_has_commands_that_write_under_results():
    assert len(COMMANDS) >= 5, COMMANDS  # the parser finds them (reproduce, compare, ngsim ...)


@pytest.mark.parametrize("command", COMMANDS, ids=[" ".join(tokens(c)[:3]) + f" {i}"
                                                    for i, c in enumerate(COMMANDS)])
def test_a_readme_command_that_writes_under_results_is_the_one_that_wrote_it(command):
    words = tokens(command)
    for out in outputs_under_results(words):
        recorded = recorded_commands(out)
        assert normal(words) in [normal(tokens(c)) for c in recorded], (
            f"the README's `{command}` writes into {out}, but no committed file there was "
            f"written by it (recorded there: {recorded}): give the recorded command, or write "
            f"to a scratch folder in the example")


def test_the_parser_and_the_comparison():
    """Worked by hand on a README of three commands."""
    text = ("x `socialdrive table --runs a --out results`\n```\nsocialdrive ngsim headways F \\\n"
            "    --out results/cal   # note\nsocialdrive voi [--preset P] --csv results/v.csv\n"
            "pip install x\n```\n")
    assert readme_commands(text) == [
        "socialdrive ngsim headways F      --out results/cal   # note",
        "socialdrive voi [--preset P] --csv results/v.csv", "socialdrive table --runs a --out results"]
    assert tokens(readme_commands(text)[1]) == ["socialdrive", "voi", "--csv", "results/v.csv"]
    a = normal(tokens("socialdrive reproduce --protocol d --out r --jobs 2 --max-runs 1"))
    assert a == normal(tokens("socialdrive reproduce --out r --protocol d"))
    assert a != normal(tokens("socialdrive reproduce --out r --protocol d --ablations"))
    assert normal(tokens("socialdrive compare --results a=1 --results b=2")) != normal(
        tokens("socialdrive compare --results b=2 --results a=1"))  # the columns' order counts
