"""Where a result came from: the command, the commit, the date and the machine's load."""
from __future__ import annotations

import os
import shlex
import subprocess
import sys
import time
from pathlib import Path


def git_commit(path: Path | str | None = None) -> str:
    """The checkout's commit (with `+dirty` when it has uncommitted changes), or ''."""
    cwd = str(path or Path(__file__).resolve().parent)
    try:
        sha = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=cwd, capture_output=True,
                             text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""
    return f"{sha}+dirty" if sha and dirty else sha


def provenance(argv: list[str] | None = None) -> dict:
    """A results file's `provenance`: command line, commit, UTC date, load average."""
    argv = sys.argv if argv is None else argv
    name = argv[0] if argv and not os.path.isabs(argv[0]) else (Path(argv[0]).name if argv else "")
    return {"command": " ".join([name] + [shlex.quote(a) for a in argv[1:]]),
            "commit": git_commit(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "loadavg": [round(x, 2) for x in os.getloadavg()]}


def write_results(path: Path | str, results, script: str, argv: list[str] | None = None,
                  indent: int = 1) -> Path:
    """Write a benchmark's JSON, {"results": ..., "provenance": ...}, with the command as
    `script` and its arguments (argv None: this process's); says where on stdout."""
    import json
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    args = sys.argv[1:] if argv is None else list(argv)
    out.write_text(json.dumps({"results": results, "provenance": provenance([script, *args])},
                              indent=indent) + "\n")
    print(f"wrote {out}")
    return out
