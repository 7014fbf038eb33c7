"""build_roadmap command line."""

import json
import subprocess
import sys

import pytest

from hrc_prm.cli import main


def test_build_then_cached(tmp_path, capsys):
    args = ["--scenario", "default", "--n-prm", "60", "--k", "6", "--seed", "1",
            "--cache-dir", str(tmp_path), "--no-progress"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("nodes", "edges", "components", "goals_reachable", "build_seconds",
                "cache_path", "hash"):
        assert key in out
    assert out["goals_reachable"] == 6 and out["cached"] is False
    assert out["cache_path"].startswith(str(tmp_path))
    assert main(args + ["--quiet"]) == 0
    cap = capsys.readouterr()
    again = json.loads(cap.out.strip())
    assert again["cached"] is True and again["hash"] == out["hash"] and cap.err == ""
    assert main(args + ["--force", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["cached"] is False


def test_errors_and_exit_codes(tmp_path, capsys):
    assert main(["--scenario", "nope", "--cache-dir", str(tmp_path)]) == 2
    assert "unknown name" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n")
    assert main(["--scenario", str(bad), "--cache-dir", str(tmp_path)]) == 2
    assert "missing" in capsys.readouterr().err
    assert main(["--n-prm", "10", "--k", "1", "--cache-dir", str(tmp_path), "--quiet"]) == 1
    assert "not connected" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["--n-prm", "many"])
    assert e.value.code == 2


def test_help_runs_as_module():
    r = subprocess.run([sys.executable, "-m", "hrc_prm.cli", "--help"], capture_output=True,
                       text=True, timeout=60,
                       env={**__import__("os").environ,
                            "PYTHONPATH": str(__import__("pathlib").Path(__file__).resolve()
                                              .parents[1])})
    assert r.returncode == 0 and "--n-prm" in r.stdout and "--force" in r.stdout
