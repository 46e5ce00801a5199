"""benchmarks.tune_classical on Ray Tune (a 2-design search on a local instance == the in-process
search), its search boxes, the adaptive-dive F* design options, and benchmarks.studies.tuned_checks."""

import json

import numpy as np
import pytest

from baselines import make_controller
from baselines.adaptive_dive import FAST_F_STAR_ROOTS, SLOW_F_STAR_ROOT, default_f_star_roots
from agents import splits
from benchmarks import tune_classical
from benchmarks.studies import tuned_checks

# the default and 1 random design on 2 screening episodes, 1 local step, the best and the default on 2 more
def tiny(row: str = "servo k=0", track: str = "nominal", seconds: str = "4") -> list[str]:
    return ["--rows", row, "--planes", "yaw", "--tracks", track, "--screen", "2", "--confirm", "2",
            "--candidates", "1", "1", "--finalists", "1", "--episode-duration", seconds]


TINY = tiny()


@pytest.mark.slow
def test_ray_tune_search_is_the_in_process_search(tmp_path):
    pytest.importorskip("ray")
    records = {}
    # 0: no Ray; 2: each stage cut into 2 Ray Tune trials, on a 1-CPU local instance (one worker process
    # and one numba compile: 39 s against 79 s on 2 CPUs at load 10; the slices still run as separate trials)
    for workers in ("0", "2"):
        out = tmp_path / f"w{workers}.json"
        ray_options = ["--num-cpus", "1", "--object-store-mb", "80"]
        assert tune_classical.main([*TINY, "--workers", workers, *ray_options, "--out", str(out)]) == 0
        records[workers] = json.loads(out.read_text())["results"][0]
    local, ray = records["0"], records["2"]
    assert len(local["candidates"]) == 3 and local["episodes"] == ray["episodes"] > 0
    for name in ("candidates", "design", "validation", "default_validation", "screen_seeds", "confirm_seeds"):
        assert ray[name] == local[name], name  # same designs, same scores to the last bit
    assert len({json.dumps(c["design"], sort_keys=True) for c in local["candidates"]}) == 3


def test_random_and_perturbed_designs_stay_in_their_boxes():
    rng = np.random.default_rng(1)
    for controller, space in tune_classical.SPACES.items():
        default = {name: (low * high) ** 0.5 for name, (low, high) in space.items()}
        designs = [tune_classical.random_design(rng, controller) for _ in range(200)]
        designs += [tune_classical.perturbed(rng, controller, d, 2.0, default) for d in designs]
        for name, (low, high) in space.items():
            values = np.array([d[name] for d in designs])
            assert low <= values.min() < values.max() <= high, (controller, name)
    # roots: log-uniform in 1 - z, so the slow root's draws crowd toward the unit circle
    slow = np.array([tune_classical.random_design(rng, "adaptive-dive")["slow_root"] for _ in range(400)])
    assert np.median(slow) > 0.5 * (0.7 + 0.995)


def test_adaptive_dive_f_star_options_default_to_the_shipped_roots():
    env = splits._single_env("BAUVDive-v0", 8.0, {}, "output")
    default = make_controller("adaptive-dive", env)
    assert default.f_star_roots == default_f_star_roots(default.nominal_arx)
    assert default.f_star_roots == default_f_star_roots(default.nominal_arx, SLOW_F_STAR_ROOT, FAST_F_STAR_ROOTS[0])
    moved = make_controller("adaptive-dive", env, slow_root=0.9, fast_root=0.3)
    kept = len(default.f_star_roots) - default.f_star_roots.count(SLOW_F_STAR_ROOT) - len(FAST_F_STAR_ROOTS)
    assert moved.f_star_roots[:kept] == default.f_star_roots[:kept]  # the plant's stable poles stay
    assert moved.f_star_roots[kept:] == (0.9,) * (len(default.f_star_roots) - kept - 3) + (0.3,) * 3
    assert not np.allclose(moved.f_star, default.f_star)
    for bad, match in (({"slow_root": 1.0}, "slow_root=1.0 is not valid"),
                       ({"fast_root": -1.5}, "fast_root=-1.5 is not valid"),
                       ({"slow_root": 0.9, "f_star_roots": (0.5,) * 8}, "give one or the other")):
        with pytest.raises(ValueError, match=match):
            make_controller("adaptive-dive", env, **bad)


def test_anti_windup_check_k2_fails_from_the_start_offset_and_k0_does_not(capsys):
    # the thesis k = 2 servo leaves the envelope within 0.15 s of a +-0.5 m start depth; k = 0 never does
    scores = tuned_checks.anti_windup(episodes=2, episode_duration=3.0)
    assert scores["servo {'k': 2}"].failed == 1.0
    assert scores["servo {'k': 0}"].failed == 0.0 and scores["servo {'k': 0, 'anti_windup': True}"].failed == 0.0
    assert scores["servo {'k': 2}"].mean_return < scores["servo {'k': 0}"].mean_return
    assert capsys.readouterr().out.count("failed") == len(tuned_checks.AW_DESIGNS)


def test_preview_runs_every_realistic_tuned_row_on_the_realistic_track(capsys):
    from baselines.tuned import TUNED

    scores = tuned_checks.preview(per_plane=2, episode_duration=3.0)
    assert set(scores) == {(plane, row) for (row, plane, track) in TUNED if track == "realistic"}
    assert all(s.episodes == 2 for s in scores.values())  # the first 2 cases a plane (6 and 8 Hz)
    assert capsys.readouterr().out.count("tuned (realistic)") == len(scores)


def _mpc_env(plane: str, track: str):
    return splits._single_env(splits.PLANES[plane], 8.0, {**splits.TRACK_KWARGS[track], "episode_duration": 2.0}, "state")


def test_mpc_search_space_validates_and_every_draw_builds():
    from baselines.mpc import DESIGN_ARGUMENTS

    name, box, flags = tune_classical.SWITCHED["mpc"]
    assert set(tune_classical.SPACES["mpc"]) | {name} <= set(DESIGN_ARGUMENTS) and not flags  # names the MPC takes
    spaces = {track: tune_classical.Tuner("mpc", "yaw", track, 2.0).space() for track in splits.TRACK_KWARGS}
    # the rate weight enters only with a rate limit (or lag): the realistic preset's, not the thesis env
    assert "rate_weight" not in spaces["nominal"] and spaces["realistic"] == tune_classical.SPACES["mpc"]
    rng = np.random.default_rng(3)
    for track, space in spaces.items():
        corners = [{n: lo for n, (lo, hi) in space.items()} | {name: box[0]}, {n: hi for n, (lo, hi) in space.items()} | {name: box[1]}]
        default = tune_classical.Tuner("mpc", "yaw", track, 2.0).default_numbers()
        draws = [tune_classical.random_design(rng, "mpc", space) for _ in range(3)]
        draws += [tune_classical.perturbed(rng, "mpc", d, 0.5, default, space) for d in draws]
        for design in corners + draws:
            assert set(design) - {name} == set(space) and isinstance(design["horizon_periods"], int)
            built = make_controller("mpc", _mpc_env("yaw", track), **design)  # ValueError if the box held a bad value
            assert built.horizon_periods == design["horizon_periods"] and built.effort_scale == design["effort_scale"]
    # the box edges are the MPC's own: one step past them is refused
    with pytest.raises(ValueError, match="observer_gain"):
        make_controller("mpc", _mpc_env("yaw", "nominal"), observer_gain=1.5)
    with pytest.raises(ValueError, match="horizon_periods=0"):
        make_controller("mpc", _mpc_env("yaw", "nominal"), horizon_periods=0)


def test_mpc_streams_are_per_search_and_the_budget_is_the_rows():
    key = ("mpc", "dive", "realistic")
    assert tune_classical.stream(0, key).random() == tune_classical.stream(0, key).random()
    assert tune_classical.stream(0, key).random() != tune_classical.stream(0, ("mpc", "yaw", "realistic")).random()
    args = tune_classical.parse_args(["--out", "x.json"])
    assert tune_classical.budget(args, "mpc") == {**tune_classical.BUDGET, **tune_classical.ROW_BUDGET["mpc"]}
    assert tune_classical.budget(args, "servo k=0") == {"screen": 12, "confirm": 36, "candidates": [20, 20], "finalists": 3}
    given = tune_classical.parse_args(["--screen", "2", "--out", "x.json"])
    assert tune_classical.budget(given, "mpc")["screen"] == tune_classical.budget(given, "servo k=2")["screen"] == 2


def test_tiny_mpc_search_runs_end_to_end_and_merges_into_the_store(tmp_path):
    from baselines import tuned
    from benchmarks import tuned_store

    out = tmp_path / "mpc.json"
    assert tune_classical.main([*tiny("mpc", "realistic", "2"), "--workers", "0", "--out", str(out)]) == 0
    result = json.loads(out.read_text())["results"][0]
    assert (result["row"], result["controller"], len(result["candidates"])) == ("mpc", "mpc", 3)
    assert all(c["screen"] for c in result["candidates"])  # no MPC design of the box is refused
    assert result["episodes"] == 2 * 3 + 2 * 2  # 3 screened, the default + 1 finalist confirmed
    # every episode is stepped to its end (2 s: 192 steps at 6 Hz, 256 at 8 Hz; one of each per 2 episodes)
    assert result["control_steps"] == result["episodes"] // 2 * (192 + 256)
    # merged into a copy of the shipped store: the MPC key replaced, every other key's text and values kept
    store = tmp_path / "tuned_designs.json"
    store.write_text(open(tuned.DESIGNS_PATH).read())
    before = tuned_store.read(str(store))
    settings = {"seed": 0, "budgets": {"mpc": tune_classical.budget(tune_classical.parse_args(["--out", "x"]), "mpc")}}
    tuned_store.write([result], "python -m benchmarks.tune_classical ...", "stamp", str(store), settings=settings)
    after = tuned_store.read(str(store))
    key = ("mpc", "yaw", "realistic")
    run = after["runs"][after["source"][key]]
    assert after["tuned"][key] == result["design"] and (run["stamp"], run["settings"]) == ("stamp", settings)
    assert after["validation"][key]["control_steps"] == result["control_steps"]
    for name in ("tuned", "validation"):
        assert {k: v for k, v in after[name].items() if k != key} == {k: v for k, v in before[name].items() if k != key}
    old_lines = set(open(tuned.DESIGNS_PATH).read().splitlines())
    kept = [line for line in old_lines if line.startswith('  {"row"') and '"mpc"' not in line]
    assert kept and set(kept) <= set(store.read_text().splitlines())  # the other rows' lines, bit for bit
    assert list(after["tuned"]) == list(before["tuned"])  # in place: the file's order kept
    assert tuned._load(str(store))[3][key] == result["design"]  # what baselines.tuned reads
