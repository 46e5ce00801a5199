"""bauv_gym.plotting_style: every policy the benchmark draws has its own (colour, line style) pair and marker."""

from bauv_gym.plotting_style import COLOURS, LINE_STYLES, policy_styles, style_of
from benchmarks.compare import POLICY_ORDER


def test_no_two_benchmark_policies_share_colour_and_line_style():
    assert len(POLICY_ORDER) > len(COLOURS)  # the case that colours alone cannot tell apart
    styles = policy_styles(POLICY_ORDER)
    assert list(styles) == POLICY_ORDER
    pairs = [(s.color, s.linestyle) for s in styles.values()]
    assert len(set(pairs)) == len(pairs)
    markers = [(s.color, s.marker) for s in styles.values()]  # the precision-effort points
    assert len(set(markers)) == len(markers)


def test_the_pairs_are_unique_for_the_first_twenty_names_and_stable():
    pairs = [style_of(i)[:2] for i in range(len(COLOURS) * len(LINE_STYLES) // 2)]  # lcm(10, 4) = 20
    assert len(set(pairs)) == len(pairs) == 20
    # a policy keeps its style whichever other names a run adds after the full order
    assert policy_styles([*POLICY_ORDER, "extra"])["ppo"] == policy_styles(POLICY_ORDER)["ppo"]
    assert policy_styles(["a", "b", "a"]) == {"a": style_of(0), "b": style_of(1)}
