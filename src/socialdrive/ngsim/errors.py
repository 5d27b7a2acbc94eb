"""The one error type of the NGSIM pipeline: bad input, named by file, line and vehicle."""

from __future__ import annotations

from pathlib import Path


class NgsimFormatError(ValueError):
    """An NGSIM file that cannot be read without guessing.

    The message always starts with the file name and, when known, the 1-based line number
    (counting a header line, as an editor shows it) or the vehicle id, so that the user can
    open the file at the offending place.  It is a ``ValueError``: the CLI turns it into
    exit code 2.
    """

    def __init__(
        self,
        path: str | Path,
        message: str,
        *,
        line: int | None = None,
        vehicle_id: int | None = None,
        column: str | None = None,
    ) -> None:
        self.path = Path(path)
        self.line = line
        self.vehicle_id = vehicle_id
        self.column = column
        where = [str(self.path)]
        if line is not None:
            where.append(f"line {line}")
        if vehicle_id is not None:
            where.append(f"vehicle {vehicle_id}")
        if column is not None:
            where.append(f"column {column}")
        super().__init__(f"{': '.join(where)}: {message}")


class NgsimDataWarning(UserWarning):
    """Rows that real NGSIM data can hold but that look wrong (e.g. a few negative speeds):
    kept, counted in :class:`~socialdrive.ngsim.validate.ReadStats` and reported once per
    file, naming the file, the count and the first line."""
