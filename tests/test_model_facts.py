"""docs/model.md quotes what `python -m benchmarks.studies.model_facts` prints (issue 14, sec. 3): the
figures are recomputed here with the command's own functions and looked up in the page at the
precision the page gives, so a change of the model that moves them fails until the page is redone."""

from __future__ import annotations

import os
import re

import pytest

from benchmarks.studies import model_facts

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def page() -> str:
    with open(os.path.join(ROOT, "docs", "model.md"), encoding="utf-8") as handle:
        return handle.read()


def _number(line: str, after: str) -> float:
    return float(re.search(re.escape(after) + r"\s*([-+]?[\d.]+(?:e[-+]?\d+)?)", line).group(1))


@pytest.fixture(scope="module")
def printed() -> dict[str, str]:
    lines = model_facts.linear_facts() + model_facts.fin_facts()
    return {"restoring": lines[0], "dive eig": lines[1], "dive tf": lines[2], "yaw eig": lines[3], "yaw tf": lines[4],
            "dive fins": lines[5], "yaw fins": lines[6], "reference": model_facts.reference_rate()}


def test_the_consequences_section_quotes_the_command(page, printed):
    assert f"z_GB W = {_number(printed['restoring'], 'z_GB W ='):.1e}".replace("e-07", "e-7") in page
    dive = [float(v) for v in printed["dive eig"].split("A ")[1].split(" 1/s")[0].split(",")]
    assert f"{dive[0]:.2f} and {dive[1]:.2f} 1/s" in page
    yaw = [float(v) for v in printed["yaw eig"].split("A ")[1].split(" 1/s")[0].split(",")]
    assert f"eigenvalues {yaw[2]:+.3f}, {yaw[0]:.3f}, 0" in page
    num = [float(v) for v in printed["dive tf"].split("num [")[1].split("]")[0].split()]
    assert f"({num[0]:.1f} s^2 - {-num[1]:.1f} s + {num[2]:.1f})" in page
    zeros = sorted(float(v) for v in printed["dive tf"].split("zeros ")[1].split(","))
    assert f"zeros at\n  {zeros[1]:+.2f} and {zeros[0]:.2f} 1/s" in page
    assert f"zero at {float(printed['yaw tf'].split('zeros ')[1]):.2f}" in page
    peak, rms = _number(printed["dive fins"], "peak"), _number(printed["dive fins"], "rms")
    assert f"up to\n  {peak:.0f} N ({rms:.0f} N rms)" in page


def test_the_realistic_preset_table_quotes_the_fin_gains(page, printed):
    force = _number(printed["dive fins"], "d f_p / d beta|")
    dive_moment, yaw_moment = (_number(printed[k], "d m_p / d beta|") for k in ("dive fins", "yaw fins"))
    assert f"dF/dbeta = {force:.0f} N/rad; dM/dbeta = {dive_moment:.3g} N m/rad dive, {yaw_moment:.3g} yaw" in page
    assert f"net force {_number(printed['dive fins'], 'rms'):.0f} N rms, {_number(printed['dive fins'], 'peak'):.0f} N peak" in page


def test_the_set_point_range_quotes_the_reference_rate(page, printed):
    assert f"up to {_number(printed['reference'], 'largest rate'):.3f} x the set point per second" in page
    three = next(line for line in printed["reference"].splitlines() if line.strip().startswith("3 m:"))
    assert f"about {_number(three, '('):.0f} deg of pitch" in page


def test_the_depth_ripple_is_the_quoted_one(page):
    line = model_facts.depth_ripple()
    assert f"({float(line.split(': ')[-1].split(' cm')[0]):.2f} cm peak depth ripple" in page, line


def test_the_controller_design_checks_quote_the_command():
    with open(os.path.join(ROOT, "docs", "controllers.md"), encoding="utf-8") as handle:
        page = handle.read()
    yaw, dive = model_facts.design_facts()
    assert f"C B = {_number(yaw, 'C B ='):+.3g} rad/s^2 per rad" in page
    zeros = [float(v) for v in yaw.split("zeros of n_c ")[1].split(",")]
    assert f"are {zeros[0]:.2f} and {zeros[1]:.2f} (= -lambda)" in page
    assert f"cond {_number(dive, 'cond(S) with the default F* ='):.1e}".replace("e+07", "e7") in page
    assert abs(_number(dive, "d* =")) < 1e-15 and "d* = 0 to rounding" in page


def test_the_servo_traps_quote_the_command():
    """docs/controllers.md's traps 1-2 and 'why not emulate': the figures `benchmarks.studies.model_facts` prints for them."""
    with open(os.path.join(ROOT, "docs", "controllers.md"), encoding="utf-8") as handle:
        page = handle.read()
    amplitudes = model_facts.fin_gain_harmonics().split("(1f, 2f, ...) ")[1].split(" N/rad")[0].split(", ")
    mean = _number(model_facts.fin_gain_harmonics(), "f_b mean")
    assert f"= {amplitudes[1]} N/rad) exceeds its mean ({mean:.1f}) minus the 1st harmonic ({amplitudes[0]})" in page
    six, eight = model_facts.servo_facts()
    assert f"max |z| = {_number(eight, 'ZOH design model: max |z| ='):.0f}, dive k = 0,\n  8 Hz" in page
    assert f"than deadbeat (|z| = {_number(eight, 'fastest digital pole |z| ='):.1g})" in page
    assert f"-{-_number(eight, 'fastest pole'):.0f} rad/s (k = 2: the same)" in page
    assert _number(six, "fastest pole") == _number(eight, "fastest pole")
    radii = [(_number(line, "Floquet radius"), _number(line, "(q_internal 5e3),")) for line in (six, eight)]
    assert (f"(Floquet\n   radius {radii[0][0]:.2f} at 6 Hz, {radii[1][0]:.2f} at 8 Hz; 1e4: "
            f"{radii[0][1]:.0f} / {radii[1][1]:.0f})") in page
    slow = [_number(line, "slowest Floquet time constant") for line in (six, eight)]
    assert f"({slow[0]:.0f}-{slow[1]:.0f} s)" in page
    slower = [_number(line, "r=1 q_internal=3e3:") for line in (six, eight)]
    assert min(slower) > max(slow) and f"r = 1 / q_internal = 3e3 slower ({slower[0]:.0f}-{slower[1]:.0f} s)" in page
    k0 = {f"{_number(line, 'slowest time constant'):.2f}" for line in (six, eight)}
    assert len(k0) == 1 and f"(slowest\n   closed-loop time constant {k0.pop()} s at 6 and 8 Hz)" in page


def test_the_lost_realistic_episode_is_the_drawn_one():
    """docs/controllers.md's MPC section: the lost realistic dive episode's heave load and wave, as the command draws them."""
    with open(os.path.join(ROOT, "docs", "controllers.md"), encoding="utf-8") as handle:
        page = handle.read()
    line = model_facts.realistic_draw()
    assert line.startswith("realistic dive, seed 920000, 6 Hz:"), line
    force, wave = _number(line, "heave load F_0"), _number(line, "wave amplitude A_F")
    assert f"seed\n920000, 6 Hz, a {force:+.2f} N heave load with an {wave:.2f} N wave" in page
