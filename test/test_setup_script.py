"""scripts/setup.sh fails early with a message naming what is missing, and is a no-op when
nothing changed."""
import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / "scripts" / "setup.sh"


def run_setup(*args, **env):
    full_env = dict(os.environ)
    full_env.pop("ROS_DISTRO", None)
    full_env.update(env)
    return subprocess.run(["bash", str(SETUP), *args], env=full_env, capture_output=True,
                          text=True, timeout=600)


def test_missing_interpreter_is_named():
    res = run_setup(HRC_PYTHON="python3.11-not-installed")
    assert res.returncode != 0
    assert "python3.11-not-installed" in res.stderr and "not found" in res.stderr


def test_wrong_ros_distro_is_refused():
    res = run_setup(ROS_DISTRO="humble")
    assert res.returncode != 0
    assert "humble" in res.stderr and "Jazzy" in res.stderr


def test_unknown_option_is_refused():
    res = run_setup("--frobnicate")
    assert res.returncode == 2 and "--frobnicate" in res.stderr


def test_second_run_is_a_no_op():
    """After one run (a no-op under test.sh, which ran setup.sh first), a second one only
    checks stamps: it installs, builds and compiles nothing and rewrites no stamp."""
    first = run_setup()
    assert first.returncode == 0, first.stderr
    venv = Path(os.environ.get("HRC_VENV", ROOT / ".venv"))
    stamps = [venv / ".hrc-requirements.sha256", ROOT / "install" / ".hrc-build.sha256",
              ROOT / "install" / ".hrc-kernels.sha256"]
    before = [p.stat().st_mtime_ns for p in stamps]
    res = run_setup()
    assert res.returncode == 0, res.stderr
    assert "requirements up to date" in res.stdout
    assert "build up to date" in res.stdout
    for word in ("installing", "colcon build", "compiling"):
        assert word not in res.stdout, res.stdout
    assert [p.stat().st_mtime_ns for p in stamps] == before
