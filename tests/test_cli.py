"""agents.cli.run_main: Ctrl-C ends a command with status 130 and one line, and the real commands stop on SIGINT
(sent to the process group, as a terminal sends it) within 10 s, leaving no result folder and no live process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from agents import cli

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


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


def live_in_group(pgid: int, wait: float) -> list[int]:
    """The processes of group `pgid` that still run (not zombies awaiting their reaper), after up to `wait` s."""
    deadline = time.monotonic() + wait
    while True:
        live = []
        for name in os.listdir("/proc"):
            try:
                with open(f"/proc/{name}/stat") as stat:
                    fields = stat.read().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":  # fields: state, ppid, pgrp, ...
                live.append(int(name))
        if not live or time.monotonic() > deadline:
            break
        time.sleep(0.2)
    if live:
        os.killpg(pgid, signal.SIGKILL)
    return live


def interrupt(argv: list[str], after: float) -> tuple[int, str, float]:
    """Run `python -m argv` in its own process group, send the group SIGINT after `after` s: (status, stderr, s to stop)."""
    env = dict(os.environ, BAUV_GYM_DISABLE_JIT="1")
    proc = subprocess.Popen([sys.executable, "-m", *argv], cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(after)
    assert proc.poll() is None, "the command ended before the signal"
    os.killpg(proc.pid, signal.SIGINT)
    start = time.monotonic()
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError(f"{argv[0]} went on for 30 s after SIGINT") from None
    stopped = time.monotonic() - start
    assert live_in_group(proc.pid, wait=5.0) == [], f"a process of {argv[0]} outlived the interrupted run"
    return proc.returncode, err, stopped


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
