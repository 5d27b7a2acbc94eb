"""DEFAULT_CHUNKSIZE is written once, in a module the CLI can import without pandas."""

from __future__ import annotations

import subprocess
import sys

import socialdrive.ngsim as ngsim
from socialdrive.cli import ngsim as cli_ngsim
from socialdrive.ngsim import pipeline, reader, store
from socialdrive.ngsim.streaming import DEFAULT_CHUNKSIZE


def test_one_chunksize_everywhere() -> None:
    assert DEFAULT_CHUNKSIZE == 100_000
    for module in (reader, store, pipeline, cli_ngsim):
        assert module.DEFAULT_CHUNKSIZE is DEFAULT_CHUNKSIZE


def test_importing_the_streaming_defaults_does_not_import_pandas() -> None:
    code = ("import sys, socialdrive.ngsim.streaming as s; "
            "assert 'pandas' not in sys.modules, 'pandas imported'; print(s.DEFAULT_CHUNKSIZE)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "100000"


def test_the_package_names_are_there_on_first_use() -> None:
    for name in ngsim.__all__:
        assert getattr(ngsim, name) is not None
    assert ngsim.CaseRule is __import__("socialdrive.ngsim.cases", fromlist=["x"]).CaseRule
    assert set(ngsim.__all__) <= set(dir(ngsim))


def test_the_lazy_table_matches_all() -> None:
    assert sorted(ngsim._WHERE) == sorted(ngsim.__all__)
