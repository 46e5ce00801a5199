"""agents.cli.run_main: Ctrl-C ends a command with status 130 and one line, and the real commands stop on SIGINT
(sent to the process group, as a terminal sends it) within 10 s, leaving no result folder and no live process."""

from __future__ import annotations

import pytest

from agents import cli
from helpers import interrupt


def test_run_main_turns_ctrl_c_into_status_130(capsys):
    def interrupted():
        raise KeyboardInterrupt

    with pytest.raises(SystemExit) as stop:
        cli.run_main(interrupted, "demo")
    assert stop.value.code == cli.INTERRUPTED == 130
    assert capsys.readouterr().err == "demo: interrupted; no partial result written\n"
    with pytest.raises(SystemExit) as stop:  # the negative control: a normal end keeps its status
        cli.run_main(lambda: 3, "demo")
    assert stop.value.code == 3


@pytest.mark.slow
@pytest.mark.parametrize("argv", [
    ["benchmarks.reproduce", "--no-figures"],
    ["agents.train", "--total-timesteps", "200000", "--n-envs", "2"],
], ids=["reproduce", "train"])
def test_a_command_stops_on_sigint_with_130_and_no_result(argv, tmp_path):
    out = tmp_path / "out"
    status, err, stopped = interrupt([*argv, "--out", str(out)], after=8.0)
    assert status == 130 and stopped < 10.0, err[-2000:]
    assert "interrupted; no partial result written" in err
    # nothing but agents.train's resume record (runs/: its arguments, logs and checkpoints, for --resume) is left
    left = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()) if out.exists() else []
    assert all(name.startswith("runs/") for name in left), left
