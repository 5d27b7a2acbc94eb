"""Fixtures of the ngsim tests: rows of the real sample as text, and a tmp scene writer."""

from __future__ import annotations

import gzip
from pathlib import Path

import pytest

#: Vehicles of the sample used by the layout tests (about 3,800 rows).
LAYOUT_VEHICLES = range(2, 14)


@pytest.fixture(scope="session")
def sample_fields(ngsim_sample: Path) -> tuple[list[str], list[list[str]]]:
    """Header names and the text fields of the sample rows of :data:`LAYOUT_VEHICLES`."""
    with gzip.open(ngsim_sample, "rt") as fh:
        header = fh.readline().strip().split(",")
        rows = []
        for line in fh:
            fields = line.strip().split(",")
            vid = int(fields[0])
            if vid > LAYOUT_VEHICLES[-1]:
                break
            if vid in LAYOUT_VEHICLES:
                rows.append(fields)
    return header, rows
