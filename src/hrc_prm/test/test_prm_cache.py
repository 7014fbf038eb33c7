"""Roadmap cache: hits, stale rebuilds, corrupt and truncated files."""

import copy

import numpy as np
import pytest
import yaml

from hrc_prm.cache import CacheError, cache_path, load_or_build, load_roadmap, save_roadmap
from hrc_prm.roadmap import build_roadmap
from hrc_prm.scenario import load_scenario, scenario_from_dict, scenario_path


@pytest.fixture(scope="module")
def scen():
    return load_scenario("default")


def _lines():
    out = []
    return out, out.append


def test_same_inputs_load_the_cache(small_roadmap, prm_cache_dir, scen):
    lines, log = _lines()
    rm = load_or_build(scen, n_prm=300, k=10, seed=0, cache_dir=prm_cache_dir, log=log)
    assert lines and lines[0].startswith("roadmap cache hit")
    assert "rebuild_reason" not in rm.meta
    assert rm.hash == small_roadmap.hash
    for name in ("nodes", "ee", "indptr", "indices", "weights", "dist", "next_hop"):
        np.testing.assert_array_equal(getattr(rm, name), getattr(small_roadmap, name))
    assert rm.goal_ids == small_roadmap.goal_ids
    assert rm.meta["loaded_seconds"] < 0.5


def test_roundtrip_has_no_pickle(small_roadmap, tmp_path):
    p = save_roadmap(small_roadmap, tmp_path / "rm.npz")
    with np.load(p, allow_pickle=False) as z:     # would raise if any array needed pickle
        assert {"nodes", "dist", "next_hop", "meta"} <= set(z.files)
    rm = load_roadmap(p, expected_hash=small_roadmap.hash)
    assert rm.n_nodes == small_roadmap.n_nodes


def test_changed_scenario_rebuilds(tmp_path, scen):
    raw = yaml.safe_load(scenario_path("default").read_text())
    lines, log = _lines()
    a = load_or_build(scen, n_prm=40, k=5, seed=1, cache_dir=tmp_path, log=log)
    assert "no cache file" in lines[0]
    del lines[:]
    moved = copy.deepcopy(raw)
    moved["cans"][0]["position"] = [0.42, -0.26]
    s2 = scenario_from_dict(moved)
    b = load_or_build(s2, n_prm=40, k=5, seed=1, cache_dir=tmp_path, log=log)
    assert "building" in lines[0] and "stale" in lines[0]
    assert a.hash != b.hash
    assert cache_path(s2, 40, 5, 1, tmp_path) == cache_path(scen, 40, 5, 1, tmp_path)
    # and the rebuilt file now serves the changed scenario
    load_or_build(s2, n_prm=40, k=5, seed=1, cache_dir=tmp_path, log=log)
    assert lines[-1].startswith("roadmap cache hit")


@pytest.mark.parametrize("damage", ["truncate", "garbage", "flip", "empty"])
def test_corrupt_cache_is_detected_and_rebuilt(tmp_path, scen, damage):
    rm = build_roadmap(scen, n_prm=40, k=5, seed=2)
    path = cache_path(scen, 40, 5, 2, tmp_path)
    save_roadmap(rm, path)
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"not a zip file at all" * 10)
    elif damage == "empty":
        path.write_bytes(b"")
    else:     # flip bytes inside the first stored array: CRC mismatch
        b = bytearray(data)
        for i in range(200, 260):
            b[i] ^= 0xFF
        path.write_bytes(bytes(b))
    with pytest.raises(CacheError, match="corrupt|missing|inconsistent"):
        load_roadmap(path, expected_hash=rm.hash)
    lines, log = _lines()
    again = load_or_build(scen, n_prm=40, k=5, seed=2, cache_dir=tmp_path, log=log)
    assert "building" in lines[0] and ("corrupt" in lines[0] or "missing" in lines[0]
                                       or "inconsistent" in lines[0])
    np.testing.assert_array_equal(again.nodes, rm.nodes)
    assert load_roadmap(path, expected_hash=rm.hash).n_nodes == rm.n_nodes


def test_force_and_env_dir(tmp_path, scen, monkeypatch):
    monkeypatch.setenv("HRC_CACHE_DIR", str(tmp_path / "envcache"))
    lines, log = _lines()
    load_or_build(scen, n_prm=40, k=5, seed=4, log=log)
    assert (tmp_path / "envcache" / "roadmap_default_n40_k5_s4.npz").exists()
    del lines[:]
    load_or_build(scen, n_prm=40, k=5, seed=4, log=log, force=True)
    assert "forced" in lines[0]


def test_wrong_hash_is_stale(small_roadmap, tmp_path):
    p = save_roadmap(small_roadmap, tmp_path / "x.npz")
    with pytest.raises(CacheError, match="stale"):
        load_roadmap(p, expected_hash="0" * 64)
