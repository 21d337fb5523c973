"""Wilson intervals and exact McNemar tests (scenarios.report.stats) against known and hand-computed values."""

import math

import pytest
from scipy.stats import binomtest

from scenarios.report.stats import (
    StatsError,
    compare_pair,
    comparison_sentence,
    mcnemar_exact,
    paired_comparisons,
    wilson_interval,
)

Z2 = 1.959963984540054**2


def test_wilson_at_the_edges_has_closed_forms():
    for n in (1, 10, 45):
        low, high = wilson_interval(0, n)
        assert low == 0.0 and high == pytest.approx(Z2 / (n + Z2), rel=1e-12)
        low, high = wilson_interval(n, n)
        assert high == 1.0 and low == pytest.approx(n / (n + Z2), rel=1e-12)


def test_wilson_known_values():
    # 44/45: the example of the report, "0.98 [0.88, 1.00]"
    low, high = wilson_interval(44, 45)
    assert (round(low, 4), round(high, 4)) == (0.8843, 0.9961)
    # 5/10, the textbook value [0.2366, 0.7634], symmetric about 1/2
    low, high = wilson_interval(5, 10)
    assert (round(low, 4), round(high, 4)) == (0.2366, 0.7634)
    assert low + high == pytest.approx(1.0)
    # wider at 90 % confidence? no: narrower (z = 1.645)
    l90, h90 = wilson_interval(5, 10, z=1.6448536269514722)
    assert low < l90 < h90 < high


def test_wilson_rejects_impossible_counts():
    for k, n in ((1, 0), (0, 0), (6, 5), (-1, 5), (True, 5), (2.0, 5)):
        with pytest.raises(StatsError):
            wilson_interval(k, n)


def test_mcnemar_on_hand_computed_tables():
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32)  # 0.0625: five to none is not significant
    assert mcnemar_exact(0, 6) == pytest.approx(2 / 64)  # 0.03125: six to none is
    assert mcnemar_exact(3, 16) == pytest.approx(2 * (1 + 19 + 171 + 969) / 2**19)
    assert mcnemar_exact(4, 6) == pytest.approx(2 * (1 + 10 + 45 + 120 + 210) / 2**10)
    assert mcnemar_exact(5, 5) == 1.0 and mcnemar_exact(7, 2) == mcnemar_exact(2, 7)
    for b, c in ((1, 9), (12, 30), (0, 18), (40, 41)):
        assert mcnemar_exact(b, c) == pytest.approx(binomtest(b, b + c, 0.5).pvalue, rel=1e-12)
    with pytest.raises(StatsError):
        mcnemar_exact(-1, 3)


def _r(method, pos, demo, seed, success, task="cuppile", proto="test2"):
    return {"task": task, "method": method, "protocol": proto, "position": pos, "demo": demo, "seed": seed,
            "success": success}


def test_pairs_are_the_same_episodes_across_seeds():
    # seed 0: a wins 4 episodes b loses; seed 1: both succeed on the same 2, b alone on 1; b misses one episode
    rs = [_r("a", 1, d, 0, True) for d in range(1, 5)] + [_r("b", 1, d, 0, False) for d in range(1, 5)]
    rs += [_r("a", 1, 1, 1, True), _r("b", 1, 1, 1, True), _r("a", 1, 2, 1, True), _r("b", 1, 2, 1, True),
           _r("a", 1, 3, 1, False), _r("b", 1, 3, 1, True), _r("a", 1, 4, 1, True)]
    rows = paired_comparisons(rs, order=("b", "a"))
    assert len(rows) == 1
    row = rows[0]
    assert (row["a"], row["b"]) == ("b", "a")  # ordered by `order`
    assert row["n"] == 7 and row["a_only"] == 1 and row["b_only"] == 4
    assert row["a_success"] == 3 and row["b_success"] == 6
    assert row["p_value"] == pytest.approx(2 * (1 + 5) / 32) and not row["significant"]
    assert comparison_sentence(row) == "no significant difference (p = 0.375)"


def test_a_significant_difference_names_the_better_method():
    rs = [_r("tp", 1, d, s, False) for d in range(1, 10) for s in (0, 1)]
    rs += [_r("promp", 1, d, s, True) for d in range(1, 10) for s in (0, 1)]
    row = paired_comparisons(rs, order=("tp", "promp"))[0]
    assert row["b_only"] == 18 and row["p_value"] == pytest.approx(2 / 2**18)
    assert comparison_sentence(row, names={"promp": "ProMP"}) == f"ProMP succeeds more often (p = {2 / 2**18:.3g})"
    assert math.isclose(compare_pair({(1,): True}, {(2,): False})["n"], 0)


def test_paired_errors_pair_by_episode_and_source_and_match_scipy():
    from scipy.stats import wilcoxon

    from scenarios.report.stats import episode_key, paired_errors

    def rec(method, demo, err, observe=None):
        return {"task": "drink", "position": 1, "demo": demo, "protocol": "test2", "seed": 0, "method": method,
                "task_error_m": err, "observe": observe}

    a = [0.001, 0.002, 0.0035, 0.004, 0.006]
    b = [0.002, 0.0021, 0.003, 0.007, 0.009]
    rs = [rec("a", d, e) for d, e in enumerate(a, 1)] + [rec("b", d, e) for d, e in enumerate(b, 1)]
    rs += [rec("a", 1, 0.5, observe=0.7), rec("b", 9, 0.5)]  # another source, an unpaired demo: left out
    rs.append({**rec("b", 2, None)} | {"demo": 8})
    (row,) = paired_errors(rs, "a", "b")
    assert (row["n"], row["a_lower"], row["b_lower"]) == (5, 4, 1)
    assert row["a_median"] == pytest.approx(0.0035) and row["b_median"] == pytest.approx(0.003)
    assert row["p_value"] == pytest.approx(wilcoxon(a, b).pvalue)
    assert episode_key(rec("a", 1, 0.0)) == episode_key({**rec("b", 1, 0.0), "observe": 1.0})
    assert paired_errors([rec("a", 1, 0.001), rec("b", 1, 0.001)], "a", "b")[0]["p_value"] == 1.0
