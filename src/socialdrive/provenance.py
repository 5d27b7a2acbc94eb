"""Where a result came from: the command line and the git revision."""

from __future__ import annotations

import functools
import platform
import shlex
import subprocess
import sys
from pathlib import Path


@functools.cache
def git_revision() -> str:
    """Short revision of the checkout holding this package, '+dirty' if it has changes outside
    `results/` (a protocol rewrites its own results files while it runs). Read once per
    process (the CLI reads it at start): a long command that ends after a commit still names
    the revision it ran."""
    root = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, text=True,
                             capture_output=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":(exclude)results"],
                               cwd=root, text=True, capture_output=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return rev + ("+dirty" if dirty else "")


def command_line() -> str:
    """The command as typed (program name without its path; `python -m socialdrive.cli` and
    the like show as `socialdrive`)."""
    name = Path(sys.argv[0]).name
    if name in ("__main__.py", "-m", "-c"):
        name = "socialdrive"
    return " ".join([name, *map(shlex.quote, sys.argv[1:])])


def provenance_header() -> str:
    return f"command: {command_line()}\nrevision: {git_revision()}\n"


def machine() -> dict[str, str]:
    """What a floating-point result depends on beyond the code: training on another CPU (other
    SIMD kernels) is not bit-identical (docs/runs.md, 'Seeds and resumption')."""
    import torch

    return {"machine": platform.machine(), "cpu": _cpu_model(),
            "torch": torch.__version__, "torch_cpu_capability":
            str(torch.backends.cpu.get_cpu_capability())}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"
