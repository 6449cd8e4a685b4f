"""Paired comparisons of two methods on the same seeded episodes."""

import pytest

from experiments.report import paired_test


def _rows(successes):
    return [{"index": i, "success": s} for i, s in enumerate(successes)]


def test_paired_test_counts_discordant_episodes_and_gives_the_exact_mcnemar_p():
    a = _rows([1] * 8 + [0] * 2 + [1] * 10)
    b = _rows([0] * 8 + [0] * 2 + [1] * 10)
    result = paired_test(a, b)
    assert (result["wins"], result["losses"], result["n"]) == (8, 0, 20)
    assert result["difference"] == pytest.approx(40.0)
    assert result["p"] == pytest.approx(2 * 0.5**8)  # two-sided binomial on 8 discordant episodes
    swapped = paired_test(b, a)
    assert (swapped["wins"], swapped["losses"], swapped["difference"]) == (0, 8, -40.0)
    assert paired_test(a, a)["p"] == 1.0  # no discordant episode, no evidence


def test_paired_test_refuses_rows_of_different_episodes():
    with pytest.raises(ValueError, match="same episodes"):
        paired_test(_rows([1, 0]), _rows([1, 0, 1]))
