"""The docs' tables that copy a committed file a command wrote are that file's figures (issue 14, sec. 3).

agents/README.md's per-seed tables of the shipped multi-seed models are each seed's `trial.json` and
`evaluation.json` (agents.tune) with the IQM row of the folder's `summary.md` (agents.aggregate, via
agents.recipe); docs/rl.md's multi-seed table is the same `summary.md`; the stage table is the
one-seed models' `agents/records/<model>-1seed/stages/stage<k>.json` records of agents.train.
Nothing is recomputed: the committed files are read and formatted at the precision the docs give,
so a model folder re-shipped without its table (or a table edited by hand) fails here.
"""

from __future__ import annotations

import json
import os

import pytest
from helpers import table_after, table_cells

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(ROOT, "agents", "models")
# model folder -> (the text just above its per-seed table in agents/README.md, the steady RMS unit)
PER_SEED = {
    "dive": ("`models/dive` (steady RMS error in m):", "m"),
    "yaw": ("`models/yaw` (steady RMS error in rad):", "rad"),
    "yaw-rl": ("`models/yaw-rl` (steady RMS error in rad):", "rad"),
    "dive-rl": ("`models/dive-rl` (steady RMS error in m):", "m"),
    "yaw-rl-realistic": ("20 realistic episodes at 8 Hz, seeds 500-519; the IQM row is", "rad"),
}


def _read(*parts: str) -> str:
    with open(os.path.join(ROOT, *parts), encoding="utf-8") as handle:
        return handle.read()


def _json(*parts: str) -> dict:
    return json.loads(_read(*parts))


def summary_row(model: str) -> dict[str, str]:
    """summary.md's one data row (agents.aggregate's markdown), by column name."""
    header, _, row = [table_cells(line) for line in _read("agents", "models", model, "summary.md").splitlines()[:3]]
    return dict(zip(header, row))


def per_seed_problems(model: str, table: list[list[str]], unit: str) -> list[str]:
    """How a per-seed table differs from the model folder's records (an empty list: it is their copy)."""
    summary = _json("agents", "models", model, "summary.json")["rows"][0]
    expected = [["seed", "training wall time", "return (raw env)", "reached 5 %", "failed",
                 "steady RMS error, median over episodes"], ["---"] * 6]
    for seed in summary["seeds"]:
        trial = _json("agents", "models", model, "seeds", f"seed{seed}", "trial.json")
        evaluation = _json("agents", "models", model, "seeds", f"seed{seed}", "evaluation.json")
        score, n = evaluation["summary"], len(evaluation["episodes"])
        expected.append([f"{seed}{' (shipped)' if seed == summary['median_seed'] else ''}", f"{trial['wall_time_s']:.0f} s",
                         f"{score['return']:.4g}", f"{round(score['reached_5pct'] * n)} / {n}",
                         f"{round(score['failed'] * n)} / {n}", f"{score['rms_error_steady_median']:.3g} {unit}"])
    iqm = summary_row(model)
    expected.append(["IQM [95 % CI]", "", iqm["return IQM [95 % CI]"], iqm["reached 5 %"], iqm["failed"],
                     f"{iqm['steady RMS (median of episodes)']} {unit}"])
    if len(table) != len(expected):
        return [f"{len(table)} rows, the records give {len(expected)}"]
    problems = []
    for got, want in zip(table, expected):
        got = got[:-1] + [got[-1].split(" (")[0]]  # "0.000529 rad (0.030 deg)": the degrees are the reader's
        if got != want:
            problems.append(f"{got} is not {want}")
    return problems


@pytest.mark.parametrize("model", sorted(PER_SEED))
def test_the_per_seed_tables_copy_the_shipped_records(model):
    anchor, unit = PER_SEED[model]
    assert per_seed_problems(model, table_after(_read("agents", "README.md"), anchor), unit) == []


@pytest.mark.parametrize("planted", ["a seed's return", "the shipped mark", "a row gone", "the IQM row", "a column gone"])
def test_the_per_seed_check_finds_each_kind_of_change(planted):
    table = table_after(_read("agents", "README.md"), PER_SEED["yaw-rl"][0])
    if planted == "a seed's return":
        table[2][2] = "-0.07598"
    elif planted == "the shipped mark":
        table[5][0], table[4][0] = "3", "2 (shipped)"
    elif planted == "a row gone":
        del table[3]
    elif planted == "the IQM row":
        table[-1][2] = table[-1][2].replace("-0.05702", "-0.05703")
    else:
        table = [row[:4] + row[5:] for row in table]
    assert per_seed_problems("yaw-rl", table, "rad")


def test_the_rl_page_quotes_the_multi_seed_summaries():
    table = table_after(_read("docs", "rl.md"), "table and wall times in agents/README.md):")
    assert [row[0] for row in table[2:]] == ["`BAUVDiveRL-v0`", "`BAUVYawRL-v0`"]
    for row, (model, unit) in zip(table[2:], (("dive-rl", "m"), ("yaw-rl", "rad"))):
        summary, per_seed = summary_row(model), _json("agents", "models", model, "summary.json")["rows"][0]
        assert row[0].strip("`") == summary["env id"] and row[1] == summary["seeds"]
        assert row[2] == summary["reached 5 %"]
        assert row[3] == "0 / 20 every seed" and per_seed["failed_per_seed"] == [0.0] * len(per_seed["seeds"])
        assert row[4].split(" (")[0] == f"{summary['steady RMS (median of episodes)']} {unit}"


def test_the_rl_page_quotes_the_staged_seed_summaries():
    """docs/rl.md's table of the `ppo` row's agents (agents.train's stages over five seeds): their summary.md rows."""
    table = table_after(_read("docs", "rl.md"), "staged agents' `summary.md`, per-seed tables in agents/README.md):")
    assert table[0] == ["model", "seeds", "return (raw env), IQM [95 % CI]", "reached 5 %, IQM [95 % CI]",
                        "failed, IQM [95 % CI]", "median RMS(output - set point), last 20 s, IQM [95 % CI]", "median seed"]
    assert [row[0] for row in table[2:]] == ["`models/dive`", "`models/yaw`"]
    for row, (model, unit) in zip(table[2:], (("dive", "m"), ("yaw", "rad"))):
        summary = summary_row(model)
        assert row[1:] == [summary["seeds"], summary["return IQM [95 % CI]"], summary["reached 5 %"], summary["failed"],
                           f"{summary['steady RMS (median of episodes)']} {unit}", summary["median seed"].split(" (")[0]]


def test_the_stage_table_copies_the_stage_records():
    table = table_after(_read("agents", "README.md"), "absolute path); `agents/recipes/` is the same chain")
    assert table[0] == ["model", "stage", "command", "wall time", "steps (cumulative)"]
    expected, model = [], None
    for row in table[2:]:
        model = row[0].strip("`") if row[0] else model
        record = _json("agents", *model.split("/"), "stages", f"stage{row[1]}.json")
        expected.append([row[0], row[1], f"`{record['command']}`", f"{record['wall_time_s'] / 60:.1f} min",
                         f"{record['timesteps']:,}"])
    assert table[2:] == expected
    assert [(r[0], r[1]) for r in table[2:]] == [("`records/dive-1seed`", "1"), ("", "2"), ("", "3"),
                                                 ("`records/yaw-1seed`", "1"), ("", "2"), ("", "3")]


# docs/rl.md's realistic-training table condenses agents/README.md's screening table: row -> (plane, variant prefix)
CONDENSED = [("dive", "(a)"), ("dive", "(b)"), ("dive", "(d)"), ("dive", "(e)"), ("yaw", "(a)"), ("yaw", "(b)"),
             ("yaw", "(e) (b)")]


def _rounded_as(quoted: str, value: str) -> bool:
    """`quoted` (e.g. '0.092 m', '6 %') is `value` (e.g. '0.0917 m', '0.06') at the quoted precision."""
    number, full = quoted.split()[0], float(value.split()[0])
    if quoted.endswith("%"):
        return abs(float(number) / 100 - full) < 1e-9
    decimals = len(number.split(".")[1]) if "." in number else 0
    # within half a unit of the quoted last digit, inclusive: '0.0031' may round the value that '0.00315' rounds
    return quoted.split()[1:] == value.split()[1:] and abs(full - float(number)) <= 0.5 * 10 ** -decimals * (1 + 1e-9)


def condensed_problems(short: list[list[str]], full: list[list[str]]) -> list[str]:
    """How docs/rl.md's rows differ from agents/README.md's they quote (empty: every figure is a rounding of its)."""
    columns = {}
    for i, name in enumerate(full[0]):  # the realistic columns come first, then the nominal ones of the same names
        columns.setdefault(name, i)
    variant = next(c for c in full[0] if c.startswith("variant"))
    rows = {(r[0], r[columns[variant]]): r for r in full[2:]}
    problems = [] if len(short) - 2 == len(CONDENSED) else [f"{len(short) - 2} rows, not {len(CONDENSED)}"]
    for row, (plane, prefix) in zip(short[2:], CONDENSED):
        source = next(r for (p, v), r in rows.items() if p == plane and v.startswith(prefix + " "))
        steps = f"{round(int(source[columns['steps a seed']].replace(',', '')) / 1000)}k"
        checks = [(row[0], plane), (row[2], steps), (row[3], source[columns["realistic: return [95 % CI]"]].split(" [")[0])]
        problems += [f"{row[:2]}: {got!r} is not {want!r}" for got, want in checks if got != want]
        for cell, name in ((row[4], "steady RMS"), (row[5], "failed")):
            if not _rounded_as(cell, source[columns[name]]):
                problems.append(f"{row[:2]} {name}: {cell!r} is not {source[columns[name]]!r}")
        if row[6]:  # "servo k=2 tuned: -159, 0.0230 m, 2.5 % failed": the classical row of the same plane
            label, figures = row[6].split(": ")
            classical = rows[(plane, f"{label} (classical)")]
            ret, rms, failed = figures.removesuffix(" failed").split(", ")
            if ret != classical[columns["realistic: return [95 % CI]"]].split(" [")[0] or not _rounded_as(
                    rms, classical[columns["steady RMS"]]) or not _rounded_as(failed, classical[columns["failed"]]):
                problems.append(f"{row[:2]}: {row[6]!r} is not the {label} row {classical[4:8]}")
    return problems


def _screening_tables() -> tuple[list[list[str]], list[list[str]]]:
    short = table_after(_read("docs", "rl.md"), "Screening (2 seeds a variant, 2026-12-13")
    full = table_after(_read("agents", "README.md"), "steady RMS = IQM over seeds of the median over completed episodes")
    return short, full


def test_the_rl_page_condenses_the_screening_table():
    assert condensed_problems(*_screening_tables()) == []


@pytest.mark.parametrize("planted", [(2, 3, "-490"), (3, 4, "0.13 m"), (5, 5, "5 %"), (1, 6, "servo k=2 tuned: -158, 0.0230 m, "
                                                                                 "2.5 % failed"), (6, 2, "600k")])
def test_the_condensed_check_finds_a_changed_figure(planted):
    short, full = _screening_tables()
    row, column, cell = planted
    short[row + 1][column] = cell
    assert condensed_problems(short, full)
