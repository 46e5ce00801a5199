"""benchmarks.studies.ripple_sensitivity: the table of rankings at each ripple scale, and its winner-changes column."""

import json

from benchmarks.studies import ripple_sensitivity


def _run(folder, scale, order):
    entries = [{"policy": p, "value": -float(i + 1), "ci": [0, 0], "n": 4, "failure_rate": 0.0} for i, p in enumerate(order)]
    rankings = [{"track": "realistic", "env_id": "BAUVDive-v0", "metric": m, "statistic": s, "entries": entries}
                for m, s, _ in ripple_sensitivity.RANKINGS]
    folder.mkdir()
    (folder / "compare.json").write_text(json.dumps({"settings": {"fin_ripple_scale": scale, "date": "d", "git_commit": "c"},
                                                     "rankings": rankings}))
    return str(folder)


def test_the_winner_column_says_whether_the_best_row_changes(tmp_path, capsys):
    same = [_run(tmp_path / "a", 1.0, ["servo", "mpc"]), _run(tmp_path / "b", 0.1, ["servo", "mpc"])]
    assert ripple_sensitivity.main(["--runs", *same]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| realistic")]
    assert len(rows) == 2 and all(row.endswith("| no |") for row in rows)
    assert "ripple 1: best 3" in ripple_sensitivity.table([ripple_sensitivity.load_run(f) for f in same])
    changed = [same[0], _run(tmp_path / "c", 0.0, ["mpc", "servo"])]  # the negative control: another winner
    text = ripple_sensitivity.table([ripple_sensitivity.load_run(f) for f in changed])
    assert all(row.endswith("| yes |") for row in text.splitlines() if row.startswith("| realistic"))
    assert "mpc -1; servo -2" in text


def test_a_row_that_not_every_run_ran_is_left_out_of_every_column(tmp_path, capsys):
    runs = [_run(tmp_path / "a", 1.0, ["mpc", "servo"]), _run(tmp_path / "b", 0.0, ["servo", "zero"])]
    assert ripple_sensitivity.main(["--runs", *runs]) == 0
    out = capsys.readouterr().out
    assert "left out of every column: mpc, zero" in out
    rows = [line for line in out.splitlines() if line.startswith("| realistic")]
    assert all("mpc" not in row and row.endswith("| no |") for row in rows)  # servo wins both, once mpc is out
