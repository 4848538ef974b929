"""Actions A1..A11 (Figure 3a) and the base gain that turns a ratio into two gains."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.rl.actions import ACTION_TABLE, STATE_RATIOS, action, actions_for_state, gains


def test_figure_3a_rows_for_s1_and_s5() -> None:
    for state, ratios in ((0, (10, 20, 30, 40, 50)), (4, (2, 3, 4, 5, 6))):
        acts = actions_for_state(state)
        assert [a.label for a in acts] == [f"A{i}" for i in range(1, 12)]
        assert [a.ratio for a in acts[:5]] == list(ratios)
        assert all(a.dominant == "coh" for a in acts[:5])
        assert [a.ratio for a in acts[5:10]] == list(ratios)
        assert all(a.dominant == "rep" for a in acts[5:10])
        assert acts[10].dominant == "equal"


def test_chosen_rows_lie_between_s1_and_s5() -> None:
    for s in (1, 2, 3):
        for i in range(5):
            assert STATE_RATIOS[4][i] <= STATE_RATIOS[s][i] <= STATE_RATIOS[0][i]
        assert list(STATE_RATIOS[s]) == sorted(STATE_RATIOS[s])


@given(state=st.integers(0, 4), index=st.integers(0, 10), base=st.floats(1e-3, 1e3))
def test_gains_have_the_action_ratio_and_the_base_gain_dominates(
    state: int, index: int, base: float
) -> None:
    a = action(state, index)
    kc, kr = gains(state, index, base)
    assert max(kc, kr) == pytest.approx(base)
    if a.dominant == "coh":
        assert kc / kr == pytest.approx(a.ratio)
    elif a.dominant == "rep":
        assert kr / kc == pytest.approx(a.ratio)
    else:
        assert kc == kr


def test_rules_read_like_figure_3a() -> None:
    assert ACTION_TABLE[0][0].rule() == "k_coh = 10 k_rep"
    assert ACTION_TABLE[0][8].rule() == "k_rep = 40 k_coh"
    assert ACTION_TABLE[4][10].rule() == "k_rep = k_coh"


@pytest.mark.parametrize(("state", "index", "base"), [(5, 0, 1.0), (0, 11, 1.0), (0, 0, 0.0)])
def test_bad_arguments_are_named(state: int, index: int, base: float) -> None:
    with pytest.raises(ValueError, match=r"state|action|base_gain"):
        gains(state, index, base)
