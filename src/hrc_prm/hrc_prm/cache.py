"""The roadmap cache: one ``.npz`` per (scenario, n_prm, k, seed), no pickle.

The file holds the arrays of :class:`~hrc_prm.roadmap.Roadmap` and a JSON metadata string
with the build hash (scenario content, robot model, build parameters). Loading checks the
hash, the format version and the array shapes; a stale file (hash mismatch) is rebuilt, a
corrupt or truncated one (zip/CRC error, missing array, bad shapes) is reported and
rebuilt, never used. Writes go to a temporary file and are renamed into place, so a killed
build leaves no half-written cache.

Location: ``cache_dir`` argument, else ``$HRC_CACHE_DIR``, else ``~/.cache/hrc``.
"""

from __future__ import annotations

import json
import os
import time
import zipfile
from pathlib import Path

import numpy as np

from .robot import RobotModel
from .roadmap import FORMAT_VERSION, Roadmap, build_hash, build_params, build_roadmap
from .scenario import Scenario, load_scenario

__all__ = ["CacheError", "default_cache_dir", "cache_path", "save_roadmap", "load_roadmap",
           "load_or_build"]

_ARRAYS = ("nodes", "ee", "indptr", "indices", "weights", "goal_nodes", "dist", "next_hop")


class CacheError(RuntimeError):
    """A cache file cannot be used (corrupt, truncated, wrong format or stale)."""


def default_cache_dir() -> Path:
    env = os.environ.get("HRC_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "hrc"


def cache_path(scenario: Scenario, n_prm: int, k: int, seed: int, cache_dir=None) -> Path:
    d = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in scenario.name)
    return d / f"roadmap_{safe}_n{int(n_prm)}_k{int(k)}_s{int(seed)}.npz"


def save_roadmap(rm: Roadmap, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = dict(rm.meta, goal_ids=list(rm.goal_ids), start_node=int(rm.start_node))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        np.savez(f, meta=np.array(json.dumps(meta, sort_keys=True)),
                 **{name: getattr(rm, name) for name in _ARRAYS})
    os.replace(tmp, path)
    return path


def load_roadmap(path, expected_hash: str | None = None) -> Roadmap:
    """Load a cache file; CacheError (saying why) if it is unusable or stale."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [n for n in ("meta",) + _ARRAYS if n not in z.files]
            if missing:
                raise CacheError(f"{path}: missing arrays {missing}")
            arrays = {n: z[n] for n in _ARRAYS}
            meta = json.loads(str(z["meta"]))
    except CacheError:
        raise
    except FileNotFoundError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError,
            json.JSONDecodeError) as e:
        raise CacheError(f"{path}: corrupt or truncated cache ({type(e).__name__}: {e})") \
            from e
    if meta.get("format") != FORMAT_VERSION:
        raise CacheError(f"{path}: format {meta.get('format')} != {FORMAT_VERSION}")
    if expected_hash is not None and meta.get("hash") != expected_hash:
        raise CacheError(f"{path}: stale (hash {str(meta.get('hash'))[:12]} != "
                         f"{expected_hash[:12]})")
    n = arrays["nodes"].shape[0]
    g = len(meta.get("goal_ids", []))
    shapes_ok = (arrays["nodes"].shape == (n, 6) and arrays["ee"].shape == (n, 3)
                 and arrays["indptr"].shape == (n + 1,)
                 and arrays["indices"].shape == arrays["weights"].shape
                 and arrays["indptr"][-1] == arrays["indices"].shape[0]
                 and arrays["goal_nodes"].shape == (g,)
                 and arrays["dist"].shape == (g, n) and arrays["next_hop"].shape == (g, n))
    if not shapes_ok:
        raise CacheError(f"{path}: inconsistent array shapes")
    return Roadmap(goal_ids=tuple(meta["goal_ids"]), start_node=int(meta["start_node"]),
                   meta=meta, **arrays)


def load_or_build(scenario, robot: RobotModel | None = None, n_prm: int = 1000, k: int = 10,
                  seed: int = 0, cache_dir=None, force: bool = False, log=print,
                  progress: bool = False) -> Roadmap:
    """The cached roadmap for these inputs; built and saved when missing, stale, corrupt or
    ``force``. ``log`` gets one line saying which happened (and why)."""
    say = log or (lambda *a, **kw: None)
    scenario = load_scenario(scenario) if not isinstance(scenario, Scenario) else scenario
    robot = robot or RobotModel.for_scenario(scenario)
    h = build_hash(scenario, robot, build_params(n_prm, k, seed))
    path = cache_path(scenario, n_prm, k, seed, cache_dir)
    reason = "forced" if force else None
    if not force:
        if path.exists():
            try:
                t = time.perf_counter()
                rm = load_roadmap(path, expected_hash=h)
                rm.meta["cache_path"] = str(path)
                rm.meta["loaded_seconds"] = time.perf_counter() - t
                say(f"roadmap cache hit: {path} ({rm.n_nodes} nodes, "
                    f"{rm.meta['loaded_seconds'] * 1e3:.1f} ms)")
                return rm
            except CacheError as e:
                reason = str(e)
        else:
            reason = "no cache file"
    say(f"roadmap cache: building {path.name} ({reason})")
    rm = build_roadmap(scenario, robot, n_prm=n_prm, k=k, seed=seed, progress=progress,
                       log=say)
    assert rm.meta["hash"] == h, "build hash and cache key disagree"
    save_roadmap(rm, path)
    rm.meta["cache_path"] = str(path)
    rm.meta["rebuild_reason"] = reason
    return rm
