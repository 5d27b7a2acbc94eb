"""Every number the README and the study pages quote from a results file is in that file.

From its first results section on, each paragraph, list or table of the README that holds a
decimal number is covered by a source line, an HTML comment that the page does not show:

    <!-- numbers from: results/compare/README.md results/dense/table2.md -->

which holds until the next source line or heading. Each decimal the covered text prints (signs
dropped; code spans and link targets left out) must be printed, as written, in one of the files
it names: quoted numbers are copied from the tables, not rounded again, so a stale or
mistyped number fails here.

The pages of the studies (`docs/studies/*.md`) are checked the same way, each from its first
heading on. A blockquote there (lines starting with `>`) is a record quoted as it was written
(the pre-registration), whose numbers are what was written then: it is left out."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCE = re.compile(r"<!--\s*numbers from:\s*(.*?)\s*-->")
DECIMAL = re.compile(r"(?<![\w.])\d+\.\d+(?![\w.])")
FIRST_RESULTS_HEADING = re.compile(r"^##\s+Results")
FIRST_HEADING = re.compile(r"^#")
STUDY_PAGES = sorted((ROOT / "docs" / "studies").glob("*.md"))


def blocks(text: str, begin: re.Pattern = FIRST_RESULTS_HEADING,
           quotes: bool = False) -> list[tuple[int, str, list[str]]]:
    """(first line, text, source files) of each block after the first heading that matches
    `begin`; code fences and the source lines themselves left out, and with `quotes` the
    blockquotes too (records quoted as written)."""
    out, sources, buf, start, fence, started = [], [], [], 0, False, False

    def flush():
        if buf:
            out.append((start, "\n".join(buf), list(sources)))
            buf.clear()

    for i, line in enumerate(text.splitlines(), start=1):
        if line.strip().startswith("```"):
            flush()
            fence = not fence
            continue
        if fence:
            continue
        if begin.match(line):
            started = True
        if not started:
            continue
        m = SOURCE.search(line)
        if m:
            flush()
            sources = m.group(1).split()
            continue
        if line.startswith("#"):
            flush()
            sources = []
            continue
        if not line.strip() or (quotes and line.startswith(">")):
            flush()
            continue
        if not buf:
            start = i
        buf.append(line)
    flush()
    return out


def decimals(text: str) -> list[str]:
    """The decimals a reader sees: code spans, link targets and image paths removed."""
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    return DECIMAL.findall(text)


def missing_numbers(text: str, sources: list[str], where: str) -> list[str]:
    """The decimals `text` prints that none of the `sources` (paths from the repository's root)
    prints."""
    printed = set()
    for name in sources:
        path = ROOT / name
        assert path.is_file(), f"{where}: source {name} is not a file"
        printed |= set(DECIMAL.findall(path.read_text()))
    return [x for x in decimals(text) if x not in printed]


README_BLOCKS = [b for b in blocks((ROOT / "README.md").read_text()) if decimals(b[1])]
STUDY_BLOCKS = [(page.relative_to(ROOT).as_posix(), *b) for page in STUDY_PAGES
                for b in blocks(page.read_text(), FIRST_HEADING, quotes=True) if decimals(b[1])]


def test_the_readme_quotes_numbers():
    assert len(README_BLOCKS) >= 5  # the parser finds the results paragraphs


@pytest.mark.parametrize(("line", "text", "sources"), README_BLOCKS,
                         ids=[f"line {b[0]}" for b in README_BLOCKS])
def test_every_quoted_number_is_in_the_file_it_comes_from(line, text, sources):
    assert sources, (f"README.md line {line} quotes {decimals(text)[:5]} ... with no "
                     f"`<!-- numbers from: FILE ... -->` line above it")
    missing = missing_numbers(text, sources, f"README.md line {line}")
    assert not missing, (f"README.md line {line}: {missing} are not printed in "
                         f"{', '.join(sources)}")


def test_the_study_pages_quote_numbers():
    pages = {b[0] for b in STUDY_BLOCKS}
    assert len(STUDY_PAGES) >= 5 and pages == {p.relative_to(ROOT).as_posix()
                                               for p in STUDY_PAGES}, pages


@pytest.mark.parametrize(("page", "line", "text", "sources"), STUDY_BLOCKS,
                         ids=[f"{b[0].removeprefix('docs/studies/')} line {b[1]}"
                              for b in STUDY_BLOCKS])
def test_every_number_a_study_page_quotes_is_in_the_file_it_comes_from(page, line, text,
                                                                        sources):
    assert sources, (f"{page} line {line} quotes {decimals(text)[:5]} ... with no "
                     f"`<!-- numbers from: FILE ... -->` line above it")
    missing = missing_numbers(text, sources, f"{page} line {line}")
    assert not missing, f"{page} line {line}: {missing} are not printed in {', '.join(sources)}"


def test_the_check_catches_a_number_the_table_does_not_hold(tmp_path):
    """Worked by hand: a source line, a table holding 6.16 and 4.87, a paragraph quoting 6.5."""
    text = ("# x\n## Results\n<!-- numbers from: a.md -->\nDQN-oracle 6.16 against 4.87 %\n\n"
            "on `interactive` 6.5 against 4.87 ([t](results/x2.5.md))\n## Other\n\nspeed 1.5\n")
    got = blocks(text)
    assert [(b[0], b[2]) for b in got] == [(4, ["a.md"]), (6, ["a.md"]), (9, [])]
    assert decimals(got[1][1]) == ["6.5", "4.87"]
    assert [x for x in decimals(got[1][1]) if x not in DECIMAL.findall("| 6.16 | -4.87 |")] \
        == ["6.5"]


def test_a_study_page_is_checked_from_its_first_heading_and_skips_quoted_records():
    """Worked by hand: text before the first heading is not checked, a blockquote is left out
    and ends the block before it, and a heading drops the source line."""
    text = ("intro 1.5\n# Study\n<!-- numbers from: a.md -->\nrate 6.16 %\n> quoted 4.8\n"
            "after 2.5\n## Next\nspeed 1.25\n")
    got = blocks(text, FIRST_HEADING, quotes=True)
    assert [(b[0], b[1], b[2]) for b in got] == [(4, "rate 6.16 %", ["a.md"]),
                                                 (6, "after 2.5", ["a.md"]),
                                                 (8, "speed 1.25", [])]
    assert blocks(text, FIRST_HEADING)[0][1] == "rate 6.16 %\n> quoted 4.8\nafter 2.5"


STATUS = re.compile(r"`(\w+)`: (\d+) of (\d+) runs, highway-env\s+check (\d+) of (\d+) "
                    r"evaluations")


def test_the_status_line_is_each_protocol_folders_progress():
    """The README's status of each protocol folder is its protocol.json's progress."""
    import json

    found = STATUS.findall((ROOT / "README.md").read_text())
    assert {f[0] for f in found} >= {"interactive", "dense"}, found
    for name, finished, runs, checked, checks in found:
        progress = json.loads((ROOT / "results" / name / "protocol.json").read_text())["progress"]
        check = progress.get("highway_check") or {}
        assert (int(finished), int(runs)) == (progress["finished"], progress["runs"]), name
        assert (int(checked), int(checks)) == (check.get("finished"), check.get("evaluations")), name
