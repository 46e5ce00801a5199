"""Issue 12, defects 3, 4, 5, 7 and the CLI parts of 8: the scripts check their arguments and --out
before any work (argparse errors, exit status 2, one line naming the value and the valid range),
exit non-zero when nothing ran, never replace earlier results without --force, write files with the
umask's mode, and swap a finished run in as a whole folder."""

import os
import stat
import sys

import pytest

from agents import atomic

UNWRITABLE = "/proc/bauv_gym_out"  # /proc takes no new entries, even for root (who passes os.access)


def _argument_error(capsys, call, *needles):
    """`call()` stops with argparse's exit status 2 and one error line holding every needle."""
    with pytest.raises(SystemExit) as exit_info:
        call()
    assert exit_info.value.code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if "error:" in line]
    assert len(lines) == 1, lines
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def _old_run(folder):
    folder.mkdir(parents=True)
    (folder / "compare.md").write_text("old table\n")
    (folder / "rms_steady.png").write_text("old figure\n")
    return {p.name: p.read_text() for p in folder.iterdir()}


def _listing(folder):
    return {p.name: p.read_text() for p in folder.iterdir()}


TINY_COMPARE = ["--track", "nominal", "--draws", "0", "--fin-frequencies", "8", "--policies", "zero",
                "--episode-duration", "0.25", "--workers", "1"]


# ----- defect 3: settings that run nothing are argument errors; no overwrite without --force ------
@pytest.mark.parametrize("argv, needles", [
    (["--policies", "nosuch"], ["'nosuch'", "zero", "servo"]),
    (["--fin-frequencies", "-8"], ["--fin-frequencies", "'-8'", "(0, 20]"]),
    (["--episode-duration", "0"], ["--episode-duration", "'0'", "> 0"]),
    (["--draws", "-1"], ["--draws", "'-1'", ">= 0"]),
    (["--workers", "0"], ["--workers", "'0'", ">= 1"]),
])
def test_compare_refuses_settings_that_run_nothing(tmp_path, capsys, argv, needles):
    from benchmarks.compare import main

    out = tmp_path / "compare"
    before = _old_run(out)
    _argument_error(capsys, lambda: main(["--out", str(out), "--force", *argv]), *needles)
    assert _listing(out) == before


def test_compare_keeps_a_non_empty_folder_without_force(tmp_path, capsys):
    from benchmarks.compare import main

    out = tmp_path / "compare"
    before = _old_run(out)
    _argument_error(capsys, lambda: main(["--out", str(out), *TINY_COMPARE]), str(out), "--force")
    assert _listing(out) == before


def test_compare_exits_non_zero_and_writes_nothing_when_no_episode_ran(tmp_path, capsys):
    from benchmarks.compare import main

    out = tmp_path / "compare"
    before = _old_run(out)
    argv = ["--out", str(out), "--force", "--track", "nominal", "--draws", "0", "--fin-frequencies", "8", "--policies", "ppo",
            "--models", str(tmp_path / "no_models"), "--episode-duration", "0.25", "--workers", "1"]
    assert main(argv) == 1
    assert "no episode ran" in capsys.readouterr().err
    assert _listing(out) == before


def test_train_refuses_zero_timesteps_and_the_shipped_model(tmp_path, capsys):
    from agents.train import parse_args

    _argument_error(capsys, lambda: parse_args(["--total-timesteps", "0", "--out", str(tmp_path / "a")]),
                    "--total-timesteps", "'0'", ">= 1")
    shipped = os.path.join(os.path.dirname(__file__), "..", "agents", "models", "dive")
    _argument_error(capsys, lambda: parse_args(["--out", shipped]), "shipped model", "--force")
    assert parse_args(["--out", shipped, "--force"]).out == shipped  # checked, not trained
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "model.zip").write_text("an earlier model")
    _argument_error(capsys, lambda: parse_args(["--out", str(busy)]), "not empty", "--force")


def test_reproduce_and_speed_refuse_before_running(tmp_path, capsys):
    from benchmarks import reproduce, speed

    out = tmp_path / "rep"
    before = _old_run(out)
    _argument_error(capsys, lambda: reproduce.main(["--out", str(out), "--quick", "--cases", "4.I", "--no-figures"]),
                    "not empty", "--force")
    _argument_error(capsys, lambda: reproduce.main(["--out", str(tmp_path / "new"), "--cases", "9.IX"]), "'9.IX'")
    assert _listing(out) == before and not (tmp_path / "new").exists()
    _argument_error(capsys, lambda: speed.Args.parse(["--repeats", "0", "--out", str(tmp_path / "s.json")]),
                    "--repeats", "'0'", ">= 1")
    _argument_error(capsys, lambda: speed.Args.parse(["--vector-seconds", "nan", "--out", str(tmp_path / "s.json")]),
                    "--vector-seconds", "'nan'")
    earlier = tmp_path / "speed.json"
    earlier.write_text("{}")
    _argument_error(capsys, lambda: speed.Args.parse(["--out", str(earlier)]), "exists", "--force")
    assert speed.Args.parse(["--out", str(earlier), "--force"]).force


def test_reproduce_exits_non_zero_when_no_case_could_run(tmp_path, monkeypatch, capsys):
    from benchmarks import reproduce

    monkeypatch.setattr(reproduce, "controller_names", lambda: ("zero",))
    out = tmp_path / "rep"
    assert reproduce.cli_main(["--out", str(out), "--quick", "--cases", "6", "--no-figures"]) == 1
    assert "no case could run" in capsys.readouterr().err
    assert not out.exists()
    assert not os.listdir(tmp_path)  # no temporary folder left beside it either


# ----- defect 4: the umask's mode --------------------------------------------------------------
def test_results_files_get_the_umask_mode(tmp_path):
    previous = os.umask(0o022)
    try:
        atomic.write_text(str(tmp_path / "a.md"), "x")
        atomic.write_json(str(tmp_path / "b.json"), {"x": 1})
        with atomic.atomic_path(str(tmp_path / "c.bin")) as tmp, open(tmp, "wb") as fh:
            fh.write(b"x")
        os.umask(0o027)
        atomic.write_text(str(tmp_path / "d.md"), "x")
    finally:
        os.umask(previous)
    mode = {p.name: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()}
    assert mode == {"a.md": 0o644, "b.json": 0o644, "c.bin": 0o644, "d.md": 0o640}


def test_a_swapped_in_run_folder_gets_the_umask_mode(tmp_path):
    previous = os.umask(0o022)
    try:
        with atomic.atomic_folder(str(tmp_path / "run")) as work:
            atomic.write_text(os.path.join(work, "e.csv"), "x")
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "run").stat().st_mode) == 0o755
    assert stat.S_IMODE((tmp_path / "run" / "e.csv").stat().st_mode) == 0o644


# ----- defect 5: --out checked first -----------------------------------------------------------
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc")
def test_an_unwritable_out_is_refused_before_any_work(tmp_path, capsys):
    from agents.train import parse_args
    from benchmarks import compare, reproduce, speed

    _argument_error(capsys, lambda: compare.main(["--out", UNWRITABLE, "--force", *TINY_COMPARE]), UNWRITABLE, "not writable")
    _argument_error(capsys, lambda: reproduce.main(["--out", UNWRITABLE, "--quick", "--cases", "4.I"]), "not writable")
    _argument_error(capsys, lambda: speed.Args.parse(["--out", UNWRITABLE + "/speed.json"]), "not writable")
    _argument_error(capsys, lambda: parse_args(["--out", UNWRITABLE]), UNWRITABLE, "not writable")


def test_an_out_that_is_a_file_is_refused(tmp_path, capsys):
    from agents.train import parse_args
    from benchmarks import compare, reproduce, speed

    a_file = tmp_path / "results.txt"
    a_file.write_text("not a folder")
    _argument_error(capsys, lambda: compare.main(["--out", str(a_file), *TINY_COMPARE]), "is a file")
    _argument_error(capsys, lambda: reproduce.main(["--out", str(a_file), "--quick", "--cases", "4.I"]), "is a file")
    _argument_error(capsys, lambda: parse_args(["--out", str(a_file)]), "is a file")
    _argument_error(capsys, lambda: parse_args(["--out", str(a_file / "sub")]), "which is a file")
    _argument_error(capsys, lambda: speed.Args.parse(["--out", str(tmp_path)]), "is a folder")
    assert a_file.read_text() == "not a folder"


# ----- defect 7: agents.train validates in the parent ------------------------------------------
@pytest.mark.parametrize("argv, needles", [
    (["--gamma", "1.0"], ["--gamma", "'1.0'", "[0, 1)"]),
    (["--repeat", "0"], ["--repeat", "'0'", ">= 1"]),
    (["--bias-limit", "5"], ["--bias-limit", "'5'"]),
    (["--bias-limit", "2"], ["bias_limit=2.0", "1.22"]),  # within (0, pi], beyond the env's 70 deg
    (["--env-id", "BAUVNope-v0"], ["'BAUVNope-v0'", "BAUVDive-v0", "BAUVYaw-v0"]),
    (["--env-id", "Pendulum-v1"], ["'Pendulum-v1'"]),
    (["--n-envs", "0"], ["--n-envs", "'0'", ">= 1"]),
    (["--init-model", "/nonexistent.zip"], ["'/nonexistent.zip'", "no such file"]),
    (["--progress-bar", "flase"], ["--progress-bar", "'flase'", "true", "false"]),
    (["--subproc", "maybe"], ["--subproc", "'maybe'"]),
    (["--fin-frequencies", "8", "-6"], ["--fin-frequencies", "'-6'"]),
    (["--reward-kind", "cubic"], ["'cubic'", "env", "sqrt"]),
    (["--batch-size", "1"], ["--batch-size", "'1'", ">= 2"]),
    (["--n-steps", "1", "--n-envs", "1"], ["--n-steps 1", "--n-envs 1", ">= 2"]),
])
def test_train_arguments_are_checked_in_the_parent(tmp_path, capsys, argv, needles):
    from agents.train import parse_args

    line = _argument_error(capsys, lambda: parse_args([*argv, "--out", str(tmp_path / "run")]), *needles)
    assert ".zip.zip" not in line
    assert not (tmp_path / "run").exists() or not os.listdir(tmp_path / "run")


@pytest.mark.parametrize("word, value", [("true", True), ("False", False), ("1", True), ("0", False),
                                         ("yes", True), ("NO", False)])
def test_train_booleans_read_only_true_or_false_words(tmp_path, word, value):
    from agents.train import parse_args

    assert parse_args(["--progress-bar", word, "--out", str(tmp_path / "run")]).progress_bar is value


# ----- defect 8: agents.evaluate names the missing file; compare swaps in a whole run ------------
def test_evaluate_names_the_missing_file(tmp_path, capsys):
    from agents.evaluate import main

    missing = str(tmp_path / "nowhere" / "model.zip")
    _argument_error(capsys, lambda: main([missing]), missing, "no such file")
    lonely = tmp_path / "lonely"
    lonely.mkdir()
    (lonely / "model.zip").write_bytes(b"")
    _argument_error(capsys, lambda: main([str(lonely / "model.zip")]), str(lonely / "train.json"), "no such file")
    _argument_error(capsys, lambda: main([str(lonely / "model.zip"), "--episodes", "0"]), "--episodes", "'0'")


def test_an_interrupted_compare_leaves_the_previous_run_whole(tmp_path, monkeypatch):
    from benchmarks import compare

    monkeypatch.chdir(tmp_path)  # the default folder: re-run without --force, as `make benchmark` does
    out = tmp_path / "results" / "compare"
    before = _old_run(out)

    def interrupted(rows, folder):
        raise KeyboardInterrupt  # after the tables, before the figures

    monkeypatch.setattr(compare, "plots", interrupted)
    with pytest.raises(KeyboardInterrupt):
        compare.main(["--out", "results/compare", *TINY_COMPARE])
    assert _listing(out) == before
    assert sorted(os.listdir(tmp_path / "results")) == ["compare"]  # the unfinished folder is gone


def test_compare_replaces_its_default_folder_as_a_whole(tmp_path, monkeypatch):
    """`make benchmark` re-runs into results/compare without --force; the new run replaces the old one."""
    from benchmarks import compare

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(compare, "plots", lambda rows, folder: None)  # figures: tested in test_agents_scripts
    out = tmp_path / "results" / "compare"
    _old_run(out)
    (out / "stale.txt").write_text("from an older version")
    assert compare.main(["--out", "results/compare", *TINY_COMPARE]) == 0
    assert sorted(os.listdir(out)) == ["compare.csv", "compare.json", "compare.md"]
    assert "old table" not in (out / "compare.md").read_text()
    assert sorted(os.listdir(tmp_path / "results")) == ["compare"]
