"""Throughput and peak memory of the whole NGSIM pipeline on a large generated file.

:func:`make_replicated_file` builds a file of about ``rows`` rows (a full US-101 period has
about 1.2 M) by replicating the 65,535-row sample: copy ``k`` gets vehicle ids (and its
Preceding/Following references) shifted by ``k * 1000`` and frames (and Global_Time)
shifted by ``k * 1200``, so the copies are separate scenes and the file stays sorted by
vehicle then frame, like the public files.  Every whole copy yields the sample's cases.

:func:`run_bench` then runs the pipeline (streaming read, compact store, case extraction,
per-frame features) twice, each time in a **fresh subprocess**:

1. timed, for ``rows_per_s``, and ``peak_rss_mb`` = the subprocess's peak resident set
   size.  On Linux this is ``VmHWM`` of ``/proc/self/status``, the same counter as
   ``resource.getrusage(RUSAGE_SELF).ru_maxrss`` except that ru_maxrss survives ``exec``
   and so would include the parent's memory at fork time (the generator's); elsewhere
   ru_maxrss is used.  ``baseline_rss_mb`` is the same measure after the imports.
2. under ``tracemalloc``, for ``traced_peak_mb``: the peak of the memory allocated by the
   pipeline itself (numpy and pandas buffers included), without the interpreter and
   the imported modules.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from socialdrive.ngsim.streaming import DEFAULT_CHUNKSIZE

SAMPLE_NAME = "us101-0750am-0805am-first65535rows.csv.gz"
ID_OFFSET = 1000
FRAME_OFFSET = 1200


def default_sample_path() -> Path:
    """``$SOCIALDRIVE_NGSIM`` (file or folder), else ``shared/data/ngsim/`` beside a parent
    of the current directory (the project's layout)."""
    env = os.environ.get("SOCIALDRIVE_NGSIM")
    if env:
        base = Path(env)
        return base / SAMPLE_NAME if base.is_dir() else base
    for parent in (Path.cwd(), *Path.cwd().parents):
        candidate = parent / "shared" / "data" / "ngsim" / SAMPLE_NAME
        if candidate.is_file():
            return candidate
    return Path("..") / "shared" / "data" / "ngsim" / SAMPLE_NAME


def _sample_fields(sample: Path) -> tuple[str, list[list[str]]]:
    """The sample's header line and its data rows split into fields (text kept verbatim)."""
    from socialdrive.ngsim.layouts import open_ngsim

    opened = open_ngsim(sample)
    try:
        header = opened.text.readline()
        rows = [line.rstrip("\r\n").split(",") for line in opened.text if line.strip()]
    finally:
        opened.close()
    expected = "Vehicle_ID,Frame_ID,Total_Frames,Global_Time"
    if not header.startswith(expected) or any(len(r) != 18 for r in rows):
        raise ValueError(f"{sample}: not the 18-column NGSIM sample CSV (header {header!r})")
    return header, rows


def _shifted_lines(rows: list[list[str]], k: int) -> list[str]:
    """Copy ``k`` of the sample: ids, references, frames and Global_Time shifted."""
    dv, df = k * ID_OFFSET, k * FRAME_OFFSET
    out = []
    for r in rows:
        pre, fol = int(r[14]), int(r[15])
        out.append(",".join((
            str(int(r[0]) + dv), str(int(r[1]) + df), r[2], str(int(r[3]) + 100 * df),
            *r[4:14], str(pre + dv if pre else 0), str(fol + dv if fol else 0), *r[16:],
        )) + "\n")
    return out


def make_replicated_file(sample: Path, out: Path, rows: int) -> int:
    """Write about ``rows`` rows (the last copy cut short) as a plain CSV; return rows."""
    header, base = _sample_fields(sample)
    if max(int(r[0]) for r in base) >= ID_OFFSET or max(int(r[1]) for r in base) >= FRAME_OFFSET:
        raise ValueError(f"{sample}: ids or frames too large to replicate with offsets "
                         f"{ID_OFFSET}/{FRAME_OFFSET}")
    written, k = 0, 0
    with open(out, "w", newline="") as fh:
        fh.write(header)
        while written < rows:
            lines = _shifted_lines(base, k)[: rows - written]
            fh.writelines(lines)
            written += len(lines)
            k += 1
    return written


def _peak_rss_mb() -> float:
    """Peak RSS of this process so far (MB): VmHWM on Linux, else ru_maxrss."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    scale = 1024.0 if sys.platform != "darwin" else 1024.0 * 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / scale


def child_main(path: Path, chunksize: int, mode: str) -> dict[str, float]:
    """Run the pipeline once in this process; ``mode`` is ``rss`` (timed) or ``trace``."""
    import tracemalloc

    from socialdrive.ngsim.pipeline import run_pipeline

    if mode == "trace":
        tracemalloc.start()
        result = run_pipeline(path, with_frames=True, chunksize=chunksize)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        return {"traced_peak_mb": peak / 2**20, "rows": result.stats.rows}
    baseline = _peak_rss_mb()
    t0 = time.perf_counter()
    result = run_pipeline(path, with_frames=True, chunksize=chunksize)
    elapsed = time.perf_counter() - t0
    counts = result.counts()
    return {"rows": result.stats.rows, "elapsed_s": elapsed,
            "rows_per_s": result.stats.rows / elapsed, "peak_rss_mb": _peak_rss_mb(),
            "baseline_rss_mb": baseline, "cases": counts["cases"],
            "yielding": counts["yielding"], "passing": counts["passing"],
            "frames": 0 if result.frames is None else len(result.frames)}


def _child(path: Path, chunksize: int, mode: str) -> dict[str, float]:
    proc = subprocess.run(
        [sys.executable, "-m", "socialdrive.bench.ngsim", str(path), str(chunksize), mode],
        capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark subprocess failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_bench(rows: int, sample: Path, chunksize: int = DEFAULT_CHUNKSIZE) -> dict[str, float]:
    """Generate the file in a temporary folder, run the pipeline in a subprocess, clean up."""
    if rows < 1:
        raise ValueError(f"--rows must be positive, got {rows}")
    if not sample.is_file():
        raise FileNotFoundError(f"{sample}: NGSIM sample not found (set SOCIALDRIVE_NGSIM "
                                "or pass --sample)")
    with tempfile.TemporaryDirectory(prefix="socialdrive-bench-ngsim-") as tmp:
        big = Path(tmp) / "us101-replicated.csv"
        t0 = time.perf_counter()
        make_replicated_file(sample, big, rows)
        generate_s = time.perf_counter() - t0
        size_mb = big.stat().st_size / 2**20
        report = _child(big, chunksize, "rss")
        report.update(_child(big, chunksize, "trace"))
    report.update(generate_s=generate_s, file_mb=size_mb, chunksize=chunksize)
    return report


if __name__ == "__main__":
    print(json.dumps(child_main(Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3])))
