"""The three NGSIM file layouts, detected from the file's first line, and how to open them.

* ``native``: the original per-period text files (``trajectories-0750am-0805am.txt``):
  18 whitespace-separated fields in NGSIM's native order, no header.  A comma-separated
  file without a header is read the same way.
* ``csv``: a header naming the 18 native columns (any order, any letter case), comma- or
  whitespace-separated, like the project's sample.
* ``combined``: the combined public CSV of all NGSIM locations (25 columns: the 18 plus
  O_Zone, D_Zone, Int_ID, Section_ID, Direction, Movement, Location).  Only rows with
  ``Location == "us-101"`` (case-insensitive) are kept.

Compression (gzip, bzip2, xz, single-member zip) is detected from the magic bytes, not
from the file name.
"""

from __future__ import annotations

import bz2
import gzip
import io
import lzma
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from socialdrive.ngsim.columns import NATIVE_COLUMNS
from socialdrive.ngsim.errors import NgsimFormatError

_MAGIC: tuple[tuple[bytes, str], ...] = (
    (b"\x1f\x8b", "gzip"),
    (b"BZh", "bz2"),
    (b"\xfd7zXZ\x00", "xz"),
    (b"PK\x03\x04", "zip"),
)


@dataclass(frozen=True)
class Layout:
    """How to parse one NGSIM file.

    Attributes:
        name: ``native``, ``csv`` or ``combined``.
        sep: field separator for pandas (``","`` or ``r"\\s+"``).
        header_lines: lines before the first data row (the header and any blank lines
            before it); the data row ``i`` (0-based) is on line ``header_lines + i + 1``.
        n_fields: fields per line (18 native, the header's count otherwise).
        positions: native column name -> 0-based field position.
        location_pos: field position of ``Location`` (combined layout only).
        compression: ``none``, ``gzip``, ``bz2``, ``xz`` or ``zip``.
    """

    name: str
    sep: str
    header_lines: int
    n_fields: int
    positions: dict[str, int]
    location_pos: int | None
    compression: str


#: Largest read from the decompressor at once: when the compressed data is cut, the bytes of
#: the failing read are lost, so this bounds how far before the cut the reported line lies.
_MAX_READ = 1 << 16


class _TailTracker(io.RawIOBase):
    """A read-only binary stream that remembers the last byte it delivered and counts the
    newlines.

    The last byte tells a file that ends mid-line (truncated download) from one that ends
    with a newline, for any compression, without a second pass; the newline count says how
    many complete lines were decompressed before the data turned out truncated or corrupt.
    """

    def __init__(self, inner: BinaryIO) -> None:
        self._inner = inner
        self.last_byte = b""
        self.newlines = 0

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: memoryview) -> int:  # type: ignore[override]
        data = self._inner.read(min(len(buffer), _MAX_READ))
        n = len(data)
        buffer[:n] = data
        if n:
            self.last_byte = data[-1:]
            self.newlines += data.count(b"\n")
        return n

    def close(self) -> None:
        self._inner.close()
        super().close()


@dataclass
class OpenedFile:
    """An open NGSIM file: the text stream to parse plus what progress and checks need."""

    text: io.TextIOWrapper
    raw: BinaryIO
    tail: _TailTracker
    size: int

    def position(self) -> int:
        """Bytes of the (possibly compressed) file consumed so far."""
        try:
            return self.raw.tell()
        except (OSError, ValueError):
            return 0

    def corrupt_message(self, compression: str, exc: BaseException) -> str:
        """Why reading stopped early: the file is cut or damaged, and after which line."""
        lines = self.tail.newlines
        where = (f"after line {lines} (lines 1..{lines} are intact)" if lines
                 else "before the end of line 1")
        if compression == "none":
            return f"reading failed {where}, at byte {self.position()} of {self.size}: {exc}"
        return (f"the {compression} data is truncated or corrupt: decompression failed "
                f"{where}, {self.position()} of {self.size} compressed bytes read ({exc}); "
                f"re-download the file")

    def ends_with_newline(self) -> bool:
        """After reading to the end: does the file end with a newline (or is it empty)?"""
        return self.tail.last_byte in (b"", b"\n")

    def close(self) -> None:
        self.text.close()
        self.raw.close()


def detect_compression(path: Path) -> str:
    """``none``, ``gzip``, ``bz2``, ``xz`` or ``zip`` from the file's first bytes."""
    with open(path, "rb") as fh:
        head = fh.read(8)
    for magic, name in _MAGIC:
        if head.startswith(magic):
            return name
    return "none"


def _open_decompressed(path: Path, raw: BinaryIO, compression: str) -> BinaryIO:
    if compression == "gzip":
        return gzip.GzipFile(fileobj=raw, mode="rb")  # type: ignore[return-value]
    if compression == "bz2":
        return bz2.BZ2File(raw, mode="rb")  # type: ignore[return-value]
    if compression == "xz":
        return lzma.LZMAFile(raw, mode="rb")  # type: ignore[return-value]
    if compression == "zip":
        try:
            archive = zipfile.ZipFile(raw)
        except (zipfile.BadZipFile, EOFError, OSError) as exc:  # the directory is at the end
            raise NgsimFormatError(path, f"the zip archive is truncated or corrupt ({exc}); "
                                         f"re-download the file") from exc
        members = [m for m in archive.namelist() if not m.endswith("/")]
        if len(members) != 1:
            raise NgsimFormatError(path, f"zip archive must hold exactly one file, holds {members}")
        return archive.open(members[0])  # type: ignore[return-value]
    return raw


def open_ngsim(path: str | Path, compression: str | None = None) -> OpenedFile:
    """Open an NGSIM file (any supported compression) as a latin-1 text stream.

    Raises:
        NgsimFormatError: ``path`` is a directory.
        FileNotFoundError: no such file.
    """
    path = Path(path)
    if path.is_dir():
        raise NgsimFormatError(path, "is a directory, not an NGSIM file; give the file's "
                                     "path")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    compression = compression or detect_compression(path)
    raw = open(path, "rb")  # closed by OpenedFile.close
    try:
        inner = _open_decompressed(path, raw, compression)
    except Exception:
        raw.close()
        raise
    tail = _TailTracker(inner)
    text = io.TextIOWrapper(io.BufferedReader(tail, buffer_size=1 << 20), encoding="latin-1",
                            newline=None)
    return OpenedFile(text=text, raw=raw, tail=tail, size=path.stat().st_size)


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _first_line(path: Path, compression: str) -> tuple[int, str]:
    """The 0-based index and the text of the first non-blank line."""
    opened = open_ngsim(path, compression)
    try:
        for index, line in enumerate(opened.text):
            if line.strip():
                return index, line.strip()
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error, lzma.LZMAError) as exc:
        raise NgsimFormatError(path, opened.corrupt_message(compression, exc)) from exc
    finally:
        opened.close()
    raise NgsimFormatError(path, "file is empty")


def _header_layout(
    path: Path, tokens: list[str], sep: str, compression: str, header_line: int
) -> Layout:
    names = [t.strip().strip('"').lower() for t in tokens]
    positions: dict[str, int] = {}
    for native in NATIVE_COLUMNS:
        matches = [i for i, n in enumerate(names) if n == native.lower()]
        if len(matches) > 1:
            raise NgsimFormatError(path, f"column {native} appears {len(matches)} times",
                                  line=header_line)
        if matches:
            positions[native] = matches[0]
    missing = [c for c in NATIVE_COLUMNS if c not in positions]
    if missing:
        raise NgsimFormatError(
            path, f"header lacks column(s) {', '.join(missing)} "
            f"(found: {', '.join(t.strip() for t in tokens)})", line=header_line)
    location = [i for i, n in enumerate(names) if n == "location"]
    name = "combined" if location else "csv"
    return Layout(name=name, sep=sep, header_lines=header_line, n_fields=len(tokens),
                  positions=positions,
                  location_pos=location[0] if location else None, compression=compression)


def detect_layout(path: str | Path) -> Layout:
    """Detect the layout of an NGSIM file from its first non-blank line.

    Raises:
        NgsimFormatError: empty file, a header without all 18 native columns, or a
            header-less file whose first line does not have 18 numeric fields.
        FileNotFoundError: no such file.
    """
    path = Path(path)
    compression = detect_compression(path) if path.is_file() else "none"
    index, first = _first_line(path, compression)
    sep = "," if "," in first else r"\s+"
    tokens = first.split(",") if sep == "," else first.split()
    if not all(_is_number(t) for t in tokens):
        return _header_layout(path, tokens, sep, compression, header_line=index + 1)
    if len(tokens) != len(NATIVE_COLUMNS):
        raise NgsimFormatError(
            path, f"no header and {len(tokens)} fields; the native NGSIM layout has "
            f"{len(NATIVE_COLUMNS)} ({' '.join(NATIVE_COLUMNS)})", line=index + 1)
    positions = {name: i for i, name in enumerate(NATIVE_COLUMNS)}
    return Layout(name="native", sep=sep, header_lines=index, n_fields=len(tokens),
                  positions=positions,
                  location_pos=None, compression=compression)
