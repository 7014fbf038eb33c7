"""A benchmark's JSON: its results and where they came from."""
import json

from hrc_common.provenance import write_results


def test_write_results_records_the_command_and_the_results(tmp_path, capsys):
    out = write_results(tmp_path / "deep" / "bench.json", [{"x": 1}], "scripts/bench_x.py",
                        ["--seeds", "3"], indent=2)
    doc = json.loads(out.read_text())
    assert doc["results"] == [{"x": 1}]
    assert doc["provenance"]["command"] == "scripts/bench_x.py --seeds 3"
    assert set(doc["provenance"]) >= {"commit", "date", "loadavg"}
    assert f"wrote {out}" in capsys.readouterr().out
