#!/usr/bin/env python3
"""Render an hrc episode to GIF/MP4 (or one PNG frame): a thin wrapper of hrc_sim.render.

Runs from a source checkout without sourcing the workspace: the packages' source folders are
put on sys.path. Usage and options: scripts/render_episode.py --help
(same as the installed console script `ros2 run hrc_sim render_episode`).
"""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for pkg in ("hrc_sim", "hrc_prm"):
    sys.path.insert(0, str(ROOT / "src" / pkg))

from hrc_sim.render import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
