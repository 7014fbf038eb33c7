"""The docs document: results tables are what their JSON gives, package READMEs stay short,
and the project speaks only of itself (no issue numbers or work sessions)."""
from __future__ import annotations

import re
import subprocess
import sys

from harness import REPO_ROOT

READMES = sorted([REPO_ROOT / "README.md", *REPO_ROOT.glob("src/*/README.md")])
RESULT_PAGES = [*READMES, REPO_ROOT / "docs" / "RESULTS.md", REPO_ROOT / "docs" / "SAFETY.md"]


def test_every_results_table_is_generated_from_its_json():
    out = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "results_table.py"), "--check",
                          *map(str, RESULT_PAGES)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    blocks = sum(p.read_text().count("<!-- results: ") for p in RESULT_PAGES)
    assert blocks >= 12


def test_package_readmes_are_short():
    for p in READMES[1:]:
        assert p.stat().st_size < 15_000, f"{p.relative_to(REPO_ROOT)}: {p.stat().st_size} bytes"


def test_no_history_in_the_code_and_docs():
    pattern = re.compile(r"issue [0-9]|\b(first|second|third|fourth|fifth|sixth|this|last|that) session",
                         re.I)
    files = [*READMES, *REPO_ROOT.glob("docs/**/*.md"), *REPO_ROOT.glob("src/**/*.py"),
             *REPO_ROOT.glob("scripts/*")]
    hits = [f"{p.relative_to(REPO_ROOT)}:{i}" for p in files if p.is_file()
            for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
            if pattern.search(line)]
    assert not hits, hits
