"""The tables docs/reproduce.md, docs/model.md and docs/controllers.md copy from a command are what the
command prints today (issue 14, sec. 3). Only the cheap, deterministic ones are recomputed here (a few
seconds): benchmarks.fidelity's ch. 3 loop table and ch. 6 zero table, benchmarks.studies.sampled_model's poles
and zeros, and the rows of baselines.adaptive_dive's table whose episodes end early; for
benchmarks.reproduce and benchmarks.fidelity's loads table, whose full runs take minutes, a quick run
must give the committed sections' stamps, columns, rows and headings (docs/testing.md, "Docs from the
commands", lists every table and what checks it)."""

from __future__ import annotations

import os
import re

import pytest

from bauv_gym.params import FINS_SEC_6_4, DiveHull, DivePlant
from benchmarks import fidelity, reproduce
from benchmarks.studies import sampled_model

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _read(name: str) -> str:
    with open(os.path.join(ROOT, name), encoding="utf-8") as handle:
        return handle.read()


def _table_rows(text: str, heading: str) -> list[str]:
    """The table lines of the section that starts with the line `heading`."""
    lines = text.split(heading, 1)[1].splitlines()[1:]
    rows, started = [], False
    for line in lines:
        if line.startswith("|"):
            rows.append(line)
            started = True
        elif started or line.startswith("#"):
            break
    return rows


@pytest.mark.parametrize("section", ["chatter", "zeros"])
def test_the_fidelity_tables_are_what_the_command_prints(section):
    printed = fidelity.SECTIONS[section]()
    heading = printed.splitlines()[0]
    assert heading.startswith("### ")
    committed = _table_rows(_read("docs/reproduce.md"), heading)
    assert committed and committed == _table_rows(printed, heading)


def test_the_sampled_model_table_is_what_the_command_prints():
    plant = DivePlant(hull=DiveHull(), fins=FINS_SEC_6_4, d_cg=0.02, fin_frequency=8.0)
    poles, zeros = sampled_model.poles_and_zeros(plant)
    page = _read("docs/model.md")
    assert f"| poles | {sampled_model._fmt(poles)} | {sampled_model._fmt(sampled_model.THESIS_POLES)} |" in page
    assert f"| zeros | {sampled_model._fmt(zeros)} | {sampled_model._fmt(sampled_model.THESIS_ZEROS)} |" in page


def _cells(row: str) -> list[str]:
    return [cell.strip() for cell in row.strip().strip("|").split("|")]


@pytest.fixture
def numpy_kernels(monkeypatch):
    """The numpy step functions (as tests/conftest.py's numpy_kernels fixture): a 3 s run needs no numba compile."""
    from bauv_gym import envs

    use_kernels = envs.BAUVEnv._use_kernels
    monkeypatch.setattr(envs.BAUVEnv, "_use_kernels", lambda self, jit=None: use_kernels(self, False if jit is None else jit))


def test_a_quick_reproduce_run_has_the_committed_columns_and_sections(tmp_path, numpy_kernels):
    """docs/reproduce.md's section is `benchmarks.reproduce --write-docs` output: the full command's stamp, the
    columns and headings a quick run prints, one row per case of the full list, the same extras per case."""
    reproduce.main(["--out", str(tmp_path), "--quick", "--cases", "3.I,4.III/ours", "--no-figures"])
    written = (tmp_path / "reproduce.md").read_text().split("\n", 1)[1]  # below the title, as --write-docs writes it
    page = _read("docs/reproduce.md")
    assert page.count(reproduce.DOCS_BEGIN) == 1 and page.count(reproduce.DOCS_END) == 1
    committed = page.split(reproduce.DOCS_BEGIN, 1)[1].split(reproduce.DOCS_END, 1)[0]
    stamp = committed.strip().splitlines()[0]
    assert re.fullmatch(r"`python -m benchmarks\.reproduce [^`]*--write-docs[^`]*`, commit [0-9a-f]{7,}, "
                        r"\d{4}-\d\d-\d\d \d\d:\d\d UTC: %d runs and the design checks in \d+ s wall, load average "
                        r"[\d.]+ at the start and [\d.]+ at the end \(\d+ cores\)\." % len(reproduce.CASES), stamp), stamp
    assert "--quick" not in stamp and "--cases" not in stamp
    lines, committed_lines = written.splitlines(), committed.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("| case |"))
    header, rule = lines[at], lines[at + 1]
    assert header in committed_lines and committed_lines[committed_lines.index(header) + 1] == rule
    rows = []
    for line in committed.split(header, 1)[1].splitlines()[2:]:
        if not line.startswith("| "):
            break
        assert len(_cells(line)) == len(_cells(header)), line  # no cell missing
        rows.append(_cells(line)[0])
    assert rows == [case.case_id for case in reproduce.CASES]  # one row per case the command lists, in its order
    headings = [line for line in committed_lines if line.startswith("## ")]
    assert [h for h in headings if not h.startswith("## Design checks")] == [l for l in lines if l.startswith("## ")]
    checks = committed.split("## Design checks", 1)[1].split("\n## ", 1)[0]
    assert len([line for line in checks.splitlines() if line.startswith("* Trap ")]) == 3 + 2 * 4  # trap 3, 1, 1 in sim, 2 x 8

    def extras(text: str) -> dict[str, list[str]]:
        block = text.split("## Per-run extras", 1)[1]
        return {line[2:].split(": ", 1)[0]: [kv.split(" = ")[0] for kv in line.split(": ", 1)[1].split(", ")]
                for line in block.splitlines() if line.startswith("* ")}

    quick = extras(written)
    assert quick and all(extras(committed).get(case) == names for case, names in quick.items()), quick


# ----- benchmarks.fidelity --write-docs: the section between docs/reproduce.md's fidelity markers ---------------
@pytest.fixture(scope="module")
def quick_fidelity() -> str:
    """`python -m benchmarks.fidelity --quick` (3 s episodes for the loads table; 3 s on the numpy kernels)."""
    from bauv_gym import envs

    use_kernels = envs.BAUVEnv._use_kernels
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(envs.BAUVEnv, "_use_kernels", lambda self, jit=None: use_kernels(self, False if jit is None else jit))
        return fidelity.main(["--quick"])


def _fidelity_section(page: str) -> str:
    assert page.count(fidelity.DOCS_BEGIN) == 1 and page.count(fidelity.DOCS_END) == 1
    return page.split(fidelity.DOCS_BEGIN, 1)[1].split(fidelity.DOCS_END, 1)[0]


# columns that do not depend on the run's length: the thesis's figures, and the beta-independent ripple (the fin
# table sampled at the control rate, whole fin periods from the first step on)
FIXED_COLUMNS = ("thesis force (N)", "ripple phi.f_a", "thesis beta_max x f_b0", "thesis moment (N m)",
                 "ripple phi.m_a", "thesis beta_max x m_b0")


def loads_problems(committed: str, printed: str) -> list[str]:
    """How the committed loads table and its notes differ from a quick run's (an empty list: the same structure)."""
    heading = next(line for line in printed.splitlines() if line.startswith("### Fin force"))
    if heading not in committed:
        return [f"no heading {heading!r}"]
    ours, theirs = _table_rows(printed, heading), _table_rows(committed, heading)
    if theirs[:2] != ours[:2]:
        return [f"header or rule {theirs[:2]} is not {ours[:2]}"]
    columns = _cells(ours[0])
    problems = [f"{len(_cells(row))} cells, not {len(columns)}: {row}" for row in theirs[2:] if len(_cells(row)) != len(columns)]
    runs = [_cells(row)[0].split(" (")[0] for row in theirs[2:]]  # "6.II/ours (terminated at ...)": the run id
    if runs != list(fidelity.LOAD_RUNS):
        problems.append(f"rows {runs}, not {list(fidelity.LOAD_RUNS)}")
    for mine, row in zip(ours[2:], theirs[2:]):
        for name in FIXED_COLUMNS:
            i = columns.index(name)
            if len(_cells(row)) == len(columns) and _cells(row)[i] != _cells(mine)[i]:
                problems.append(f"{_cells(row)[0]} {name}: {_cells(row)[i]}, the command prints {_cells(mine)[i]}")
        problems += [f"{_cells(row)[0]}: {cell!r} is not a number" for cell in _cells(row)[1:]
                     if not re.fullmatch(r"-?\d+(\.\d+)?", cell)]
    notes = lambda text: [line for line in text.split(heading, 1)[1].split("\n### ", 1)[0].splitlines()  # noqa: E731
                          if line and not line.startswith("|")]
    problems += [f"note {line!r} is not in the docs" for line in notes(printed) if line not in notes(committed)]
    return problems


def test_the_fidelity_section_has_the_full_commands_stamp_and_a_quick_runs_sections(quick_fidelity):
    section = _fidelity_section(_read("docs/reproduce.md"))
    stamp = section.strip().splitlines()[0]
    assert re.fullmatch(r"`python -m benchmarks\.fidelity --write-docs`, commit [0-9a-f]{7,}, \d{4}-\d\d-\d\d \d\d:\d\d UTC: "
                        r"sections chatter, loads, zeros in \d+ s wall, load average [\d.]+ at the start and [\d.]+ at "
                        r"the end \(\d+ cores\)\.", stamp), stamp
    headings = [line for line in quick_fidelity.splitlines() if line.startswith("### ")]
    assert len(headings) == len(fidelity.SECTIONS) and [l for l in section.splitlines() if l.startswith("### ")] == headings


def test_the_fidelity_loads_table_has_a_quick_runs_structure(quick_fidelity):
    assert quick_fidelity.startswith("`python -m benchmarks.fidelity --quick`, commit ")
    assert loads_problems(_fidelity_section(_read("docs/reproduce.md")), quick_fidelity) == []


def _drop_column(table_line: str, at: int) -> str:
    cells = table_line.strip().strip("|").split("|")
    return "|" + "|".join(cells[:at] + cells[at + 1:]) + "|"


@pytest.mark.parametrize("planted", ["a column gone", "a row gone", "rows swapped", "a thesis figure changed",
                                     "a cell emptied", "a note changed", "the rule gone"])
def test_the_loads_check_finds_each_kind_of_change(quick_fidelity, planted):
    section = _fidelity_section(_read("docs/reproduce.md"))
    rows = _table_rows(section, next(l for l in section.splitlines() if l.startswith("### Fin force")))
    table = "\n".join(rows)
    if planted == "a column gone":
        changed = "\n".join(_drop_column(row, 5) for row in rows)
    elif planted == "a row gone":
        changed = "\n".join(rows[:3] + rows[4:])
    elif planted == "rows swapped":
        changed = "\n".join(rows[:2] + [rows[3], rows[2]] + rows[4:])
    elif planted == "a thesis figure changed":
        changed = table.replace("| 5.I | 30 |", "| 5.I | 31 |")
    elif planted == "a cell emptied":
        changed = table.replace("| 4.I/2 m | 12 | ", "| 4.I/2 m | 12 |  | ", 1).replace(" | 22.23 |", " |", 1)
    elif planted == "a note changed":
        changed, section = table, section.replace("6.II 76 N, 0.48 N m", "6.II 76 N, 0.49 N m")
    else:
        changed = "\n".join(rows[:1] + rows[2:])
    assert changed != table or planted == "a note changed"
    assert loads_problems(section.replace(table, changed), quick_fidelity)


# ----- python -m baselines.adaptive_dive: docs/controllers.md's "Measured results" table -------------------------
# the cases whose episodes end within seconds (the thesis F* rows, our F* from the thesis theta_p(0), case II at 2 m):
# 15 of the 27 rows in about 3 s of CPU on the numpy kernels; the other 12 run 60 s episodes (about 20 s)
QUICK_ADAPTIVE_DIVE = (1, 2, 3, 4, 7)


def test_the_adaptive_dive_table_is_what_the_command_prints(numpy_kernels):
    from baselines import adaptive_dive

    committed = _table_rows(_read("docs/controllers.md"), "### Measured results")
    cases = tuple(adaptive_dive.REPORT_CASES[i] for i in QUICK_ADAPTIVE_DIVE)
    printed = adaptive_dive.report(cases).splitlines()
    assert committed[:2] == printed[:2]
    assert [tuple(_cells(row)[:4]) for row in committed[2:]] == [
        (label, reference, str(target), str(scale)) for label, reference, target, _ in adaptive_dive.REPORT_CASES
        for scale in (0.75, 1.0, 1.25)]  # every case the command runs, in its order
    assert all(row in committed for row in printed[2:]), [row for row in printed[2:] if row not in committed]


# ----- the prose of docs/reproduce.md's fidelity points quotes the fidelity section --------------------------------
def _fidelity_prose() -> str:
    page = _read("docs/reproduce.md")
    return " ".join(page.split("## Fidelity points", 1)[1].split(fidelity.DOCS_BEGIN, 1)[0].split())


def test_the_fidelity_points_quote_the_ch3_orbit_and_the_ch6_zeros():
    """Points 1 and 5: the figures the prose quotes, recomputed with the command's functions (2 s)."""
    prose = _fidelity_prose()
    slow, fast = fidelity.yaw_orbit(16, 20.0), fidelity.yaw_orbit(256, 20.0)
    assert f"radius per fin period {slow.radius_mean_gain:.5f}, the lambda mode; next mode " \
           f"{slow.next_mean_gain:.2f} / {slow.next_harmonics:.2f}" in prose
    assert f"beta swings {slow.beta_min_deg:.0f} ... {slow.beta_max_deg:+.0f} deg at 128 Hz" in prose
    assert f"but {fast.beta_min_deg:.0f} ... {fast.beta_max_deg:+.0f} deg at 2048 Hz" in prose
    zeros = [[float(z) for z in _cells(row)[1].split(", ")] + [int(_cells(row)[2])]
             for row in _table_rows(fidelity.zeros_section(), fidelity.zeros_section().splitlines()[0])[2:]]
    one = [j for j, row in enumerate(zeros) if row[-1] == 1]
    quoted = re.search(r"At (\d+) of (\d+) phases \(j = ([\d, -]+)\) one zero, ([\d.]+), is outside", prose)
    listed = [j for part in quoted.group(3).split(", ") for j in
              (range(int(part.split("-")[0]), int(part.split("-")[1]) + 1) if "-" in part else [int(part)])]
    assert (int(quoted.group(1)), int(quoted.group(2)), listed) == (len(one), len(zeros), one)
    assert {f"{row[2]:.4f}" for row in zeros} >= {quoted.group(4)}  # the zero near 1.13 at every phase
    two = [row[0] for row in zeros if row[-1] == 2]
    other = re.search(rf"at the other {len(two)}, a zero at (-[\d.]+) \.\.\. (-[\d.]+) is outside too", prose)
    # the prose rounds the zeros to 3 decimals, the table to 4: -1.0025 in the table may be -1.003
    assert other and all(abs(float(q) - v) <= 0.00055 for q, v in zip(other.groups(), (max(two), min(two)))), other
    assert f"(two unstable zeros: {zeros[0][0]:.3f}, {zeros[0][2]:.3f})" in prose and zeros[0][-1] == 2


def test_the_fidelity_points_quote_the_loads_table():
    """Point 4: its figures are the committed loads table's (which a quick run checks above)."""
    prose, section = _fidelity_prose(), _fidelity_section(_read("docs/reproduce.md"))
    heading = next(line for line in section.splitlines() if line.startswith("### Fin force"))
    rows = _table_rows(section, heading)
    cells = {_cells(row)[0].split(" (")[0]: dict(zip(_cells(rows[0]), _cells(row))) for row in rows[2:]}
    for run in ("3.I/ours", "5.I"):
        assert f"{cells[run]['per fin f']} / {cells[run]['thesis force (N)']} N in {run}" in prose
    assert f"{cells['4.I/2 m']['per fin f']} / " not in prose  # 2 m against the thesis's 25 m: no ratio
    assert f"the arm: {float(cells['4.I/2 m']['net m_p']):.0f} N m." in prose
    for run in ("6.I/ours", "6.II/ours"):
        assert f"{cells[run]['thesis beta_max x f_b0']} vs {cells[run]['thesis force (N)']} N" in prose
    assert f"bias part {cells['4.I/2 m']['bias beta phi.f_b']} N per fin" in prose
    assert f"its force is the ripple ({cells['6.I/ours']['ripple phi.f_a']} of {cells['6.I/ours']['per fin f']} N)" in prose
    notes = section.split(heading, 1)[1]
    sec33 = re.search(r"sec3\.3 set.*?phi\.f_a: .*?peak ([\d.]+);.*?phi\.m_a: .*?peak ([\d.]+);", notes)
    assert f"alone peaks at {sec33.group(1)} N per fin" in prose and f"peaks at {float(sec33.group(2)):.2f} N m" in prose
    per_rad = re.findall(r"(\d\.\w+) (\d+) N, ([\d.]+) N m", notes.split("per rad): ", 1)[1].splitlines()[0])
    force, moment = [int(f) for _, f, _ in per_rad], [float(m) for _, _, m in per_rad]
    assert f"figure / beta_max = {min(force)}-{max(force)} N/rad and {min(moment):.2f}-{max(moment):.2f} N m/rad" in prose


def test_the_controllers_page_quotes_the_ch3_orbit():
    """docs/controllers.md's K_hat(0) row: the ch. 3 loop figures of `benchmarks.fidelity --sections chatter`."""
    row = next(line for line in _read("docs/controllers.md").splitlines() if line.startswith("| K_hat(0) | 20 | 4 |"))
    calm, slow, fast = fidelity.yaw_orbit(16, 4.0), fidelity.yaw_orbit(16, 20.0), fidelity.yaw_orbit(256, 20.0)
    for quoted in (f"radius per fin period {slow.radius_mean_gain:.5f}, the slow lambda mode; next mode "
                   f"{slow.next_mean_gain:.2f} / {slow.next_harmonics:.2f}",
                   f"({fidelity.open_loop_r_ripple_deg_s():.2f} deg/s half peak-to-peak open loop)",
                   f"beta swings {slow.beta_min_deg:.0f} ... {slow.beta_max_deg:+.0f} deg at K = 20 "
                   f"(r ripple {slow.r_ripple_deg_s:.2f} deg/s",
                   f"against {calm.beta_min_deg:.0f} ... {calm.beta_max_deg:+.0f} deg at K = 4",
                   f"(r {fast.r_ripple_deg_s:.2f} deg/s, beta {fast.beta_min_deg:.0f} ... {fast.beta_max_deg:+.0f} deg"):
        assert quoted in row, quoted


# ----- benchmarks.fidelity --write-docs itself ---------------------------------------------------------------------
@pytest.mark.parametrize("flags, named", [(["--quick"], "--quick"), (["--sections", "loads"], "--sections 'loads'"),
                                          (["--quick", "--sections", "zeros"], "--quick or --sections 'zeros'")])
def test_fidelity_write_docs_refuses_a_partial_run(flags, named, capsys):
    with pytest.raises(SystemExit):
        fidelity.parse_args(["--write-docs", *flags])
    assert f"not with {named}" in capsys.readouterr().err


def _fidelity_docs_copy(tmp_path, monkeypatch) -> tuple[str, str]:
    """A copy of docs/reproduce.md for --write-docs, and 1 s episodes for the loads table."""
    committed = _read("docs/reproduce.md")
    path = tmp_path / "reproduce.md"
    path.write_text(committed)
    monkeypatch.setattr(fidelity, "DOCS_PATH", str(path))
    monkeypatch.setattr(fidelity, "EPISODE_S", 1.0)
    return str(path), committed


def _outside_fidelity(text: str) -> tuple[str, str]:
    before, rest = text.split(fidelity.DOCS_BEGIN, 1)
    return before, rest.split(fidelity.DOCS_END, 1)[1]


def test_fidelity_write_docs_replaces_only_its_section_with_the_stamped_output(tmp_path, monkeypatch, numpy_kernels):
    path, committed = _fidelity_docs_copy(tmp_path, monkeypatch)
    printed = fidelity.main(["--write-docs"])
    page = open(path, encoding="utf-8").read()
    assert _outside_fidelity(page) == _outside_fidelity(committed)  # the prose and the reproduce section are kept
    section = _fidelity_section(page)
    assert section.strip() == printed.strip()
    assert section.strip().startswith("`python -m benchmarks.fidelity --write-docs`, commit ")
    assert " UTC: sections chatter, loads, zeros in " in section and "load average" in section
    assert len([line for line in section.splitlines() if line.startswith("### ")]) == 3
    assert not [f for f in os.listdir(tmp_path) if ".tmp" in f]  # written atomically


def test_fidelity_write_docs_leaves_the_docs_when_a_run_cannot_run(tmp_path, monkeypatch, numpy_kernels):
    path, committed = _fidelity_docs_copy(tmp_path, monkeypatch)

    from benchmarks import reproduce as module

    monkeypatch.setattr(module, "controller_names", lambda: ("servo", "adaptive-yaw"))  # 6.I/ours cannot run
    with pytest.raises(SystemExit, match=r"6\.I/ours could not run \(not available: controller 'adaptive-dive'"):
        fidelity.main(["--write-docs"])
    assert open(path, encoding="utf-8").read() == committed
