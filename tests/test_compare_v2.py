"""Benchmark v2 (issue 9): track case lists, seed disjointness, the statistics on known samples, a tiny
run of each track with every policy on the same cases, and the docs written from a run."""

import json
import math
import os

import numpy as np
import pytest

from bauv_gym.evaluation import Trajectory, bootstrap_ci, cvar_worst, effort_metrics, summarize, wilson_interval
from agents import tracks


# ----- case lists --------------------------------------------------------------------------------
def test_nominal_track_keeps_the_pre_v2_cases():
    cases = tracks.nominal_cases(20, (6.0, 8.0))
    assert len(cases) == 2 * 2 * 23
    dive8 = [c for c in cases if c.env_id == "BAUVDive-v0" and c.fin_frequency == 8.0]
    assert [c.seed for c in dive8[:3]] == [2009, 2010, 2011]
    assert dive8[1].reset_options() == {"target": 2.0, "fin_scale": 1.0} and dive8[1].keep
    assert [c.seed for c in dive8[3:]] == list(range(2109, 2129)) and all(c.options == () for c in dive8[3:])
    assert len(tracks.nominal_cases(47, (6.0, 8.0))) // 2 >= 100  # the full run: >= 100 per plane


@pytest.mark.parametrize("env_id", tracks.ENV_IDS)
def test_held_out_conditions_are_the_documented_ones(env_id):
    cases = [c for c in tracks.held_out_cases(2) if c.env_id == env_id]
    by_name = {}
    for c in cases:
        by_name.setdefault(c.name, []).append(c)
    assert {c.fin_frequency for c in cases} == {5.0, 7.0, 8.0, 10.0}
    assert by_name["fin scale 0.6"][0].reset_options() == {"fin_scale": 0.6}
    assert by_name["fin scale 1.4"][0].reset_options() == {"fin_scale": 1.4}
    per_coef = by_name["per-coefficient 0.75/1.25"][0].reset_options()["fin_scale"]
    assert per_coef.shape == (9, 4) and set(np.unique(per_coef)) == {0.75, 1.25}
    assert dict(by_name["fin set sec6.4"][0].env_kwargs) == {"fin_set": "sec6.4"}
    edge, small = tracks.EDGE_TARGETS[env_id], tracks.SMALL_TARGETS[env_id]
    assert [c.reset_options()["target"] for c in by_name["set point +-edge"]] == [edge, -edge]
    assert [c.reset_options()["target"] for c in by_name["set point +-small"]] == [small, -small]
    starts = [np.asarray(c.reset_options()["initial_state"]) for n, cs in by_name.items() if n.startswith("start") for c in cs]
    expected = {"BAUVDive-v0": {(2, 0.5), (3, math.radians(5.0))}, "BAUVYaw-v0": {(2, math.radians(5.0)), (1, 0.1)}}[env_id]
    assert {(int(np.flatnonzero(x)[0]), abs(float(x[np.flatnonzero(x)[0]]))) for x in starts} == expected
    assert len(tracks.held_out_cases(10)) // 2 >= 100
    assert len(tracks.held_out_cases(2)) == len(tracks.held_out_cases(2, {"episode_duration": 1.0}))


def test_realistic_track_uses_the_realistic_preset():
    cases = tracks.realistic_cases(4)
    assert all(dict(c.env_kwargs)["realism"] == "realistic" and c.options == () for c in cases)
    assert [c.fin_frequency for c in cases[:4]] == [6.0, 8.0, 6.0, 8.0]


# ----- seeds -------------------------------------------------------------------------------------
def test_held_out_and_realistic_seeds_avoid_training_validation_and_nominal_seeds():
    reserved = tracks.training_seeds()
    assert {0, 1, 2, 3, 10_000, 500, 519} <= reserved  # shipped models: seed 0, 4 envs; eval env; README validation
    cases = tracks.held_out_cases(10) + tracks.realistic_cases(100)
    tracks.check_seeds(cases)
    assert not {c.seed for c in cases} & reserved
    clash = [tracks.Case("held-out", "BAUVDive-v0", 8.0, "x", 2)]
    with pytest.raises(AssertionError, match="were used in training"):
        tracks.check_seeds(clash)
    with pytest.raises(AssertionError):
        tracks.check_seeds([tracks.Case("realistic", "BAUVDive-v0", 8.0, "x", 2109)])
    assert not {c.seed for c in tracks.held_out_cases(10)} & {c.seed for c in tracks.realistic_cases(100)}
    shared = [tracks.Case("held-out", "BAUVDive-v0", 8.0, "x", 950_000), tracks.Case("realistic", "BAUVDive-v0", 8.0, "x", 950_000)]
    with pytest.raises(AssertionError, match="share seeds"):
        tracks.check_seeds(shared)


# ----- statistics on known samples ---------------------------------------------------------------
def test_wilson_interval_matches_the_closed_form():
    low, high = wilson_interval(5, 100)
    z, p, n = 1.959963984540054, 0.05, 100
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    assert (low, high) == pytest.approx((centre - half, centre + half), abs=1e-12)
    assert wilson_interval(0, 100) == (0.0, pytest.approx(0.03699, abs=1e-5))
    assert wilson_interval(100, 100)[1] == 1.0
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_bootstrap_ci_covers_the_known_mean_and_shrinks_with_n():
    rng = np.random.default_rng(1)
    small, large = rng.normal(3.0, 1.0, 100), rng.normal(3.0, 1.0, 1600)
    lo, hi = bootstrap_ci(small)
    assert lo < 3.0 < hi and hi - lo == pytest.approx(2 * 1.96 / 10, rel=0.25)  # ~ +-1.96 sigma / sqrt(n)
    lo2, hi2 = bootstrap_ci(large)
    assert (hi2 - lo2) < (hi - lo) / 3
    assert bootstrap_ci([2.0, 2.0, 2.0]) == (2.0, 2.0)
    assert all(math.isnan(v) for v in bootstrap_ci([1.0]))
    s = summarize([1.0, 2.0, 3.0, float("nan"), 10.0])
    assert s.n == 4 and s.mean == 4.0 and s.median == 2.5 and s.median_ci[0] <= 2.5 <= s.median_ci[1]


def test_cvar_is_the_mean_of_the_worst_tenth():
    values = np.arange(1.0, 101.0)
    assert cvar_worst(values, 0.1) == pytest.approx(np.mean(np.arange(91.0, 101.0)))
    assert cvar_worst([5.0, float("nan"), 1.0], 0.1) == 5.0  # at least one value, NaN ignored


def test_effort_metrics_on_a_square_wave():
    """beta = +-A alternating every half fin period: swing 2A, RMS A, rate 2A / T_c at each switch."""
    f, T, duration, per = 8.0, 1.0 / 128, 30.0, 16
    n = int(duration / T) + 1
    t = np.arange(n) * T
    k = np.arange(n)
    beta = np.where(((k - 1) // (per // 2)) % 2 == 0, 0.2, -0.2)
    beta[0] = 0.0
    traj = Trajectory(t, np.zeros(n), np.zeros(n), np.zeros(n), beta, np.zeros((n, 4)), np.zeros(n), np.zeros(n),
                      -1.0, False, 1.0, 1.0)
    m = effort_metrics(traj, T, f, duration)
    assert m["rms_beta"] == pytest.approx(0.2)
    assert m["beta_p2p_steady"] == pytest.approx(0.4)
    switches = np.count_nonzero(np.diff(beta))
    assert m["rms_beta_rate"] == pytest.approx(math.sqrt(((0.2 / T) ** 2 + (switches - 1) * (0.4 / T) ** 2) / (n - 1)))
    assert (m["beta_p5"], m["beta_p95"]) == (pytest.approx(-0.2), pytest.approx(0.2))
    failed = Trajectory(t[:50], *(np.zeros(50),) * 3, beta[:50], np.zeros((50, 4)), np.zeros(50), np.zeros(50), -9.0, True, 1.0, 1.0)
    assert math.isnan(effort_metrics(failed, T, f, duration)["beta_p2p_steady"])


# ----- tiny runs of each track -------------------------------------------------------------------
MODELS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "agents", "models")
TINY = ["--quick", "--workers", "1", "--policies", "zero", "servo", "ppo", "--episode-duration", "1.5",
        "--bootstrap", "100"]


@pytest.mark.slow
@pytest.mark.parametrize("track", tracks.TRACKS)
def test_a_tiny_run_of_each_track(track, tmp_path):
    from benchmarks.compare import main

    out = tmp_path / "out"
    assert main(["--out", str(out), "--track", track, *TINY]) == 0
    data = json.loads((out / "compare.json").read_text())
    episodes = data["episodes"]
    assert {e["track"] for e in episodes} == {track}
    policies = {e["policy"] for e in episodes}
    assert policies == {"zero", "servo k=0 (ch4/5)", "servo k=2 (ch4/5)", "servo k=0 tuned", "servo k=2 tuned", "ppo"}
    # every policy (every training seed of the multi-seed `ppo`) on the same cases, seeds and draws
    cases = {}
    for e in episodes:
        cases.setdefault((e["policy"], e.get("train_seed")), []).append((e["env_id"], e["case"], e["seed"], e["target"], e["fin_scale"]))
    assert len({json.dumps(sorted(v)) for v in cases.values()}) == 1 and len({s for p, s in cases if p == "ppo"}) == 5
    agg = data["aggregates"][0]
    assert {"failure_ci", "cvar10_rms_error_steady", "metrics"} <= set(agg)
    assert {"mean_ci", "median_ci"} <= set(agg["metrics"]["rms_beta_rate"])
    assert {r["metric"] for r in data["rankings"]} == {"return", "rms_error_steady"}
    ranked = {e["policy"] for r in data["rankings"] for e in r["entries"]}
    assert ranked == {"zero", "servo k=0 tuned", "servo k=2 tuned", "ppo"}  # thesis settings with a tuned row: reference only
    text = (out / "compare.md").read_text()
    assert f"## Track: {track}" in text and "Ranking" in text and "Wilson" in text
    assert data["settings"]["seeds"][track] and data["settings"]["date"]
    for png in ("precision_effort.png", "rms_steady.png"):
        assert (out / png).stat().st_size > 1000
    if track == "realistic":
        assert any(e["fin_scale"] != 1.0 for e in episodes)


@pytest.mark.slow
def test_write_docs_writes_compare_md_and_the_summary_section(tmp_path, monkeypatch):
    from benchmarks import compare, compare_report

    monkeypatch.chdir(tmp_path)
    (tmp_path / "docs" / "results").mkdir(parents=True)
    summary = tmp_path / compare_report.SUMMARY_PATH
    summary.write_text("# x\n\nkept\n")
    argv = ["--out", str(tmp_path / "out"), "--track", "nominal", "--write-docs", *TINY, "--models", MODELS]
    assert compare.main(argv) == 0
    doc = (tmp_path / compare_report.DOCS_PATH).read_text()
    assert doc == (tmp_path / "out" / "compare.md").read_text() and "Commit `" in doc
    text = summary.read_text()
    assert text.count(compare_report.SUMMARY_BEGIN) == 1 and text.startswith("# x\n\nkept\n")
    # the links are relative to the summary's folder: the full tables beside it, the figures in docs/figures
    assert "| nominal | dive | ppo |" in text and "](../figures/precision_effort.png)" in text and "](compare.md)" in text
    assert (tmp_path / "docs" / "figures" / "precision_effort.png").stat().st_size > 1000
    assert compare.main(argv[:1] + [str(tmp_path / "out2")] + argv[2:]) == 0  # again: the section replaced, not added
    assert summary.read_text().count(compare_report.SUMMARY_BEGIN) == 1


def _doc_structure(text: str) -> list[str]:
    """Headings, table headers and each table row's label cells (policy; policy and metric): what a
    run of another size must reproduce, without its numbers."""
    shape = []
    for line in text.splitlines():
        if line.startswith("#"):
            shape.append(line.split(":")[0] if line.startswith("# ") else line)
        elif line.startswith("| ") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            header = cells[0] in ("policy", "track")
            shape.append(" | ".join(cells) if header else " | ".join(c for c in cells[:3] if not any(ch.isdigit() for ch in c)))
    return shape


@pytest.mark.slow
def test_docs_written_by_a_quick_run_have_the_committed_structure(tmp_path, monkeypatch):
    """docs/results/compare.md and docs/results/summary.md's section are what `benchmarks.compare --write-docs`
    writes: a quick run of every track and default policy gives the same tables (rows, columns)."""
    from benchmarks import compare, compare_report

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    committed_doc = open(os.path.join(root, compare_report.DOCS_PATH)).read()
    committed_summary = open(os.path.join(root, compare_report.SUMMARY_PATH)).read()
    monkeypatch.chdir(tmp_path)
    # the figures are not part of the structure compared here (the tiny runs above check they are written):
    # drawing them is about a fifth of this run
    monkeypatch.setattr(compare, "plots", lambda rows, out: None)
    (tmp_path / "docs" / "results").mkdir(parents=True)
    (tmp_path / compare_report.SUMMARY_PATH).write_text(committed_summary)
    argv = ["--out", str(tmp_path / "out"), "--quick", "--workers", "1", "--driver", "single", "--episode-duration", "2",
            "--bootstrap", "100", "--models", MODELS, "--write-docs"]
    assert compare.main(argv) == 0
    assert _doc_structure((tmp_path / compare_report.DOCS_PATH).read_text()) == _doc_structure(committed_doc)

    def section(text: str) -> str:
        return text.split(compare_report.SUMMARY_BEGIN, 1)[1].split(compare_report.SUMMARY_END, 1)[0]

    written = (tmp_path / compare_report.SUMMARY_PATH).read_text()
    assert _doc_structure(section(written)) == _doc_structure(section(committed_summary))
    assert written.split(compare_report.SUMMARY_BEGIN)[0] == committed_summary.split(compare_report.SUMMARY_BEGIN)[0]


def test_tuned_rows_run_the_design_tuned_for_the_track():
    """nominal and held-out run the nominal-tuned design, realistic the realistic one (baselines/tuned.py)."""
    from agents import policy_table
    from baselines.tuned import TUNED

    spec = next(p for p in policy_table.POLICIES if p.label == "servo k=2 tuned")
    case = {t: next(c for c in cases if c.env_id == "BAUVYaw-v0") for t, cases in
            (("nominal", tracks.nominal_cases(1, (8.0,))), ("held-out", tracks.held_out_cases(1)),
             ("realistic", tracks.realistic_cases(2)))}
    assert policy_table.design_of(spec, case["nominal"]) == TUNED[("servo k=2", "yaw", "nominal")]
    assert policy_table.design_of(spec, case["held-out"]) == TUNED[("servo k=2", "yaw", "nominal")]
    assert policy_table.design_of(spec, case["realistic"]) == TUNED[("servo k=2", "yaw", "realistic")]
    thesis = next(p for p in policy_table.POLICIES if p.label == "servo k=2 (ch4/5)")
    assert policy_table.design_of(thesis, case["realistic"]) == {"k": 2} and not thesis.ranked
