"""Uncertainty of success rates and paired tests between methods (DESIGN.md "What a verdict must satisfy").

- :func:`wilson_interval`: the Wilson score interval of a binomial proportion
  (Wilson 1927), ``(p̂ + z²/2n ± z sqrt(p̂(1-p̂)/n + z²/4n²)) / (1 + z²/n)``;
  unlike the normal (Wald) interval it stays inside [0, 1] and is not empty
  at 0/n or n/n.
- :func:`mcnemar_exact`: the exact McNemar test of two methods scored on the
  same episodes: under the null hypothesis (equal success probability) each
  discordant pair (one method succeeds, the other fails) goes either way with
  probability 1/2, so ``b ~ Binomial(b + c, 1/2)``; the two-sided p-value is
  ``min(1, 2 P(X <= min(b, c)))``.
- :func:`paired_comparisons`: every pair of methods on the episodes both ran,
  paired by (task, position, demo, protocol, seed).
- :func:`paired_errors`: the errors behind the successes, paired the same way
  (and by the demonstrations' source: ``--vary``, ``--observe``, ...): both
  medians, in how many pairs one is lower, and the two-sided Wilcoxon
  signed-rank p-value (scipy).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from itertools import combinations
from typing import Any

import numpy as np
from scipy.stats import wilcoxon

from scenarios.episode.spec import SOURCE_FIELDS
from tpinfer import TPInferError

#: z of a two-sided 95 % interval, Φ⁻¹(0.975).
Z95 = 1.959963984540054

#: Significance level of the report's verdicts.
ALPHA = 0.05

#: The keys that identify one episode across methods.
PAIR_KEYS: tuple[str, ...] = ("task", "position", "demo", "protocol", "seed")


class StatsError(TPInferError, ValueError):
    """A count is negative, not an integer, or larger than its total."""


def _count(x: Any, name: str) -> int:
    if isinstance(x, bool) or not isinstance(x, int) or x < 0:
        raise StatsError(f"{name} must be a non-negative integer count, got {x!r}")
    return x


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval ``(low, high)`` of ``successes`` out of ``n`` (95 % for the default z).

    Raises:
        StatsError: n = 0 (no episodes: no interval), or successes outside 0..n.
    """
    k, n = _count(successes, "successes"), _count(n, "n")
    if n == 0 or k > n:
        raise StatsError(f"wilson_interval: need 0 <= successes <= n and n >= 1, got {k}/{n}")
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n)) / denom
    low, high = max(0.0, centre - half), min(1.0, centre + half)
    if k == 0:
        low = 0.0
    if k == n:
        high = 1.0
    return low, high


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value of ``b`` and ``c`` discordant pairs (binomial test, p = 1/2).

    ``p = min(1, 2 Σ_{i <= min(b, c)} C(b + c, i) / 2^(b + c))``; 1.0 without discordant pairs.
    """
    b, c = _count(b, "b"), _count(c, "c")
    m = b + c
    if m == 0:
        return 1.0
    tail = sum(math.comb(m, i) for i in range(min(b, c) + 1))
    return min(1.0, 2.0 * tail / 2.0**m)


def _episodes(results: Sequence[dict[str, Any]]) -> dict[tuple, dict[str, bool]]:
    """{(task, protocol): {method: {(position, demo, seed): success}}} (the last record of a key wins)."""
    out: dict[tuple, dict[str, dict[tuple, bool]]] = defaultdict(lambda: defaultdict(dict))
    for r in results:
        if r.get("protocol") is None:
            continue
        key = (int(r["position"]), int(r["demo"]), int(r.get("seed") or 0))
        out[(r["task"], r["protocol"])][r["method"]][key] = bool(r.get("success"))
    return out


def compare_pair(a: dict[tuple, bool], b: dict[tuple, bool], alpha: float = ALPHA) -> dict[str, Any]:
    """McNemar on the episodes two methods share: n, both rates, the discordant counts, p, a verdict."""
    keys = sorted(set(a) & set(b))
    a_only = sum(a[k] and not b[k] for k in keys)
    b_only = sum(b[k] and not a[k] for k in keys)
    p = mcnemar_exact(a_only, b_only)
    return {
        "n": len(keys),
        "a_success": sum(a[k] for k in keys),
        "b_success": sum(b[k] for k in keys),
        "a_only": a_only,
        "b_only": b_only,
        "p_value": p,
        "significant": p < alpha,
    }


def paired_comparisons(results: Sequence[dict[str, Any]], alpha: float = ALPHA,
                       order: Sequence[str] = ()) -> list[dict[str, Any]]:
    """Exact McNemar tests of every pair of methods on the same episodes, per task and protocol.

    Episodes are paired by (task, position, demo, protocol, seed); a pair of
    methods is compared on the episodes both ran (``n``). Each row: ``task``,
    ``protocol``, ``a``, ``b`` (method names, ``a`` first in ``order``),
    ``n``, ``a_success``, ``b_success``, ``a_only`` (a succeeded, b failed),
    ``b_only``, ``p_value`` and ``significant`` (p < ``alpha``).
    """
    rank = {m: i for i, m in enumerate(order)}
    rows = []
    for (task, proto), by_method in sorted(_episodes(results).items()):
        methods = sorted(by_method, key=lambda m: (rank.get(m, len(rank)), m))
        for a, b in combinations(methods, 2):
            row = compare_pair(by_method[a], by_method[b], alpha)
            if row["n"]:
                rows.append({"task": task, "protocol": proto, "a": a, "b": b, **row})
    return rows


def episode_key(result: dict[str, Any]) -> tuple:
    """What identifies a record's episode across methods: :data:`PAIR_KEYS` and the demonstrations' source
    (``data``, ``setups``, ``vary``, ``observe``, ``replan_hz``; ``observe`` None as 1.0)."""
    source = tuple(1.0 if k == "observe" and result.get(k) is None else result.get(k) for k in SOURCE_FIELDS)
    return tuple(result.get(k) for k in PAIR_KEYS) + source


def paired_errors(results: Sequence[dict[str, Any]], a: str, b: str,
                  metric: str = "task_error_m") -> list[dict[str, Any]]:
    """``metric`` of methods ``a`` and ``b`` on the episodes both ran with a value, per task and protocol.

    Each row: ``task``, ``protocol``, ``a``, ``b``, ``n`` pairs, ``a_median``, ``b_median`` (in the
    metric's unit), ``a_lower`` (pairs where ``a``'s value is below ``b``'s), ``b_lower`` and
    ``p_value`` (two-sided Wilcoxon signed-rank; 1.0 when every pair is equal).
    """
    values: dict[str, dict[tuple, float]] = {a: {}, b: {}}
    for r in results:
        if r.get("method") in values and r.get(metric) is not None:
            values[r["method"]][episode_key(r)] = float(r[metric])
    groups: dict[tuple[str, str], list[tuple[float, float]]] = defaultdict(list)
    for key in sorted(set(values[a]) & set(values[b]), key=str):
        groups[(key[0], key[3])].append((values[a][key], values[b][key]))
    rows = []
    for (task, proto), pairs in sorted(groups.items(), key=str):
        x, y = np.array(pairs).T
        p = float(wilcoxon(x, y).pvalue) if np.any(x != y) else 1.0
        rows.append({"task": task, "protocol": proto, "a": a, "b": b, "n": len(pairs),
                     "a_median": float(np.median(x)), "b_median": float(np.median(y)),
                     "a_lower": int(np.sum(x < y)), "b_lower": int(np.sum(y < x)), "p_value": p})
    return rows


def comparison_sentence(row: dict[str, Any], alpha: float = ALPHA, names: dict[str, str] | None = None) -> str:
    """The verdict of a :func:`paired_comparisons` row in words (``names``: display names of methods)."""
    p = row["p_value"]
    if p >= alpha:
        return f"no significant difference (p = {p:.3g})"
    better = row["a"] if row["a_only"] > row["b_only"] else row["b"]
    return f"{(names or {}).get(better, better)} succeeds more often (p = {p:.3g})"


__all__ = ["ALPHA", "PAIR_KEYS", "StatsError", "Z95", "compare_pair", "comparison_sentence", "episode_key",
           "mcnemar_exact", "paired_comparisons", "paired_errors", "wilson_interval"]
