"""The statistics a verdict names: exact binomial intervals of an onset fraction, equivalence within a margin
stated beforehand (two one-sided tests), paired differences over the seeds, and how many seeds would decide an
undecided verdict.

A verdict is one of ``"holds"``, ``"fails"`` or ``"undecided"``: a finding that an effect is small holds when
the 90 % interval of the effect lies inside its margin (two one-sided tests at 5 % each, TOST), fails when the
interval lies wholly outside the margin, and is undecided otherwise; an onset fraction is above (or below) one
half when its exact 95 % interval (Clopper-Pearson) lies above (or below) it, undecided otherwise.

>>> lo, hi = binomial_interval(1, 3)
>>> round(lo, 4), round(hi, 4)
(0.0084, 0.9057)
>>> equivalence(0.02, 0.03, 10, 0.1)["verdict"]
'holds'
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special, stats

#: the verdicts a statistic can give
VERDICTS = ("holds", "fails", "undecided")


def binomial_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) two-sided ``level`` interval of a fraction observed as ``k`` of ``n``
    (scipy.stats.binomtest); (nan, nan) for ``n = 0``."""
    k, n = int(k), int(n)
    if n == 0:
        return (math.nan, math.nan)
    if not 0 <= k <= n:
        raise ValueError(f"expected 0 <= k <= n, not k = {k}, n = {n}")
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return (float(ci.low), float(ci.high))


def fraction_verdict(k: int, n: int, half: float = 0.5, level: float = 0.95) -> str:
    """``"above"`` / ``"below"`` when the exact ``level`` interval of ``k`` of ``n`` lies above / below
    ``half``, else ``"undecided"``."""
    lo, hi = binomial_interval(k, n, level)
    if lo > half:
        return "above"
    if hi < half:
        return "below"
    return "undecided"


def seeds_to_decide_fraction(k: int, n: int, half: float = 0.5, level: float = 0.95, most: int = 10_000) -> int | None:
    """The fewest seeds at which the observed proportion ``k/n`` would give an exact interval excluding ``half``
    (the count of a decided verdict: ``n`` itself; None where no count up to ``most`` would, e.g. at k/n = 1/2)."""
    p = k / n
    if p == half:
        return None
    for m in range(max(n, 1), most + 1):
        j = round(p * m)
        if fraction_verdict(j, m, half, level) != "undecided":
            return m
    return None


def equivalence(mean: float, se: float, dof: float, margin: float, alpha: float = 0.05) -> dict:
    """Two one-sided tests that an effect estimated as ``mean`` +- ``se`` (Student t with ``dof`` degrees of
    freedom) lies within ``+-margin``: the ``1 - 2 alpha`` interval, the larger of the two one-sided p values,
    and the verdict (holds: the interval inside the margin; fails: wholly outside; undecided otherwise)."""
    if not se > 0 or not dof > 0:
        raise ValueError(f"expected se > 0 and dof > 0, not se = {se}, dof = {dof}")
    # Student's t through scipy.special (stdtr: the CDF, stdtrit: its inverse), the functions scipy.stats.t
    # evaluates, with the same bits and without its per-call overhead (10 us here instead of 540 us)
    t = special.stdtrit(dof, 1.0 - alpha)
    lo, hi = mean - t * se, mean + t * se
    p_lower = special.stdtr(dof, -(mean + margin) / se)  # H0: effect <= -margin (the upper tail at +x)
    p_upper = special.stdtr(dof, (mean - margin) / se)  # H0: effect >= +margin
    p = float(max(p_lower, p_upper))
    if -margin < lo and hi < margin:
        verdict = "holds"
    elif hi < -margin or lo > margin:
        verdict = "fails"
    else:
        verdict = "undecided"
    return {"mean": float(mean), "se": float(se), "dof": float(dof), "low": float(lo), "high": float(hi),
            "margin": float(margin), "p": p, "verdict": verdict}


def paired_differences(a, b) -> tuple[float, float, int]:
    """Mean, standard error and count of the differences ``a - b`` over the seeds both have (NaN pairs left
    out): the same bed under two settings, so that the bed-to-bed scatter cancels."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"expected paired arrays of one shape, not {a.shape} and {b.shape}")
    d = (a - b)[np.isfinite(a) & np.isfinite(b)]
    n = int(d.size)
    if n < 2:
        return (float(d.mean()) if n else math.nan, math.nan, n)
    return (float(d.mean()), float(d.std(ddof=1) / math.sqrt(n)), n)


def paired_equivalence(a, b, margin: float, alpha: float = 0.05) -> dict:
    """:func:`equivalence` of the paired differences ``a - b`` (:func:`paired_differences`), with ``n - 1``
    degrees of freedom; also the count of pairs."""
    mean, se, n = paired_differences(a, b)
    if n < 2 or not se > 0:
        return {"mean": mean, "se": se, "dof": n - 1, "low": math.nan, "high": math.nan, "margin": margin,
                "p": math.nan, "verdict": "undecided", "n": n}
    out = equivalence(mean, se, n - 1, margin, alpha)
    out["n"] = n
    return out


def seeds_to_decide_equivalence(mean: float, sd: float, margin: float, alpha: float = 0.05,
                                most: int = 10_000) -> int | None:
    """The fewest seeds at which an effect of this ``mean`` and seed-to-seed standard deviation ``sd`` would be
    decided (its ``1 - 2 alpha`` interval inside or wholly outside ``+-margin``); None where none up to ``most``
    would (an effect on the margin itself)."""
    if abs(abs(mean) - margin) == 0 or not sd > 0:
        return None
    for n in range(2, most + 1):
        if equivalence(mean, sd / math.sqrt(n), n - 1, margin, alpha)["verdict"] != "undecided":
            return n
    return None


def group_equivalence(groups, margin: float, alpha: float = 0.05, scatter: tuple[float, int] | None = None) -> dict:
    """Is each group's mean within ``+-margin`` (a fraction) of the mean over the groups? Two one-sided tests per
    group (:func:`equivalence`) on its relative deviation ``m_i / M - 1`` (``M`` the unweighted mean of the group
    means), with the scatter of a seed pooled within the groups: the relative deviations ``x / m_i - 1`` of every
    seed from its group's mean, ``s^2 = sum (x / m_i - 1)^2 / sum (n_i - 1)`` (or ``scatter``: such an ``(s, dof)``
    pooled more widely). The standard error of ``m_i - M`` propagates the scatter of every group mean into it:
    ``Var = s^2 [(1 - 1/k)^2 m_i^2 / n_i + sum_(j != i) m_j^2 / (k^2 n_j)]``, over ``M^2``.

    ``groups``: a list of arrays of seed values (groups with fewer than two finite values left out). Returns the
    verdict over all groups (``holds`` when every group holds, ``fails`` when one fails, else ``undecided``),
    the per-group results (``mean``, ``low``, ``high`` as fractions), ``s`` and ``dof``, and ``seeds``: how many
    seeds per group would decide the undecided groups (the largest over them; None where none would).

    >>> r = group_equivalence([[1.0, 1.1, 0.9], [1.02, 1.12, 0.92]], 0.1)
    >>> r["verdict"], round(r["s"], 4), r["dof"]
    ('holds', 0.099, 4)
    """
    vals = [np.asarray(g, float)[np.isfinite(np.asarray(g, float))] for g in groups]
    vals = [v for v in vals if v.size >= 2]
    k = len(vals)
    if k < 2:
        return {"verdict": "undecided", "groups": [], "s": math.nan, "dof": 0, "seeds": None, "k": k}
    means = np.array([v.mean() for v in vals])
    n = np.array([v.size for v in vals], float)
    if scatter is None:
        dev2 = sum(float(np.sum((v / m - 1.0) ** 2)) for v, m in zip(vals, means))
        dof = int(np.sum(n - 1))
        s = math.sqrt(dev2 / dof)
    else:
        s, dof = scatter
    M = float(means.mean())
    out = []
    for i in range(k):
        var = (1 - 1 / k) ** 2 * means[i] ** 2 / n[i] + sum(means[j] ** 2 / (k**2 * n[j]) for j in range(k) if j != i)
        se = s * math.sqrt(var) / M
        r = equivalence(means[i] / M - 1.0, se, dof, margin, alpha) if se > 0 else \
            {"mean": float(means[i] / M - 1.0), "se": 0.0, "low": float(means[i] / M - 1.0),
             "high": float(means[i] / M - 1.0), "margin": margin, "p": math.nan,
             "verdict": "holds" if abs(means[i] / M - 1.0) < margin else "fails"}
        out.append(r)
    verdicts = [r["verdict"] for r in out]
    verdict = "fails" if "fails" in verdicts else "holds" if all(v == "holds" for v in verdicts) else "undecided"
    seeds = None
    if verdict == "undecided":
        need = [seeds_to_decide_equivalence(r["mean"], r["se"] * math.sqrt(n[i]), margin, alpha)
                for i, r in enumerate(out) if r["verdict"] == "undecided"]
        seeds = None if any(m is None for m in need) else max(need)
    return {"verdict": verdict, "groups": out, "s": float(s), "dof": int(dof), "seeds": seeds, "k": k}
