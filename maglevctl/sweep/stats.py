"""The distribution of every figure over the samples, and which parameter moves it.

Summary: per figure the mean, the sample standard deviation (n - 1), the 99.7th percentile
(numpy's linear interpolation; three sigma of a normal), min, max and n, over the samples
where the figure exists (a settle time needs sites that settled).

Sensitivity: Spearman's rank correlation rho of each ordered parameter with each figure,
with its two-sided p-value (scipy.stats.spearmanr). Ranks rather than values, because the
figures respond to the parameters monotonically but not linearly (a settle time in whole
periods, a count of sites out of spec), and a few extreme samples should not decide the
ranking. With independently drawn parameters rho is also the standardized rank-regression
coefficient; ``r2_rank``, the R^2 of the ranks of a figure regressed on the ranks of all the
ordered parameters, says how much of the figure's spread they explain together. The rest,
1 - r2_rank, is the noise (the seed) and what ranks cannot show (interactions, non-monotone
effects). A seed (``*.seed``), a switch or a string has no order to rank and is not
correlated: its effect is in that rest.

A rank correlation says how reliably a parameter moves a figure, not how far: ``effect`` is
the least-squares slope of the figure on the parameter times the parameter's standard
deviation over the samples (in the figure's SI unit: what one sd of the tolerance moves it
by), ``effect_rel`` the same as a fraction of the figure's mean. A rho near 1 with an
effect_rel of 1e-5 is real and negligible.

Which parameter matters most: for each figure, the parameter with the largest |rho| among
those with p < ALPHA; over all figures, the one that leads the most figures (ties: the
larger mean |rho|).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

PERCENTILE = 99.7
ALPHA = 0.01
"""A correlation counts as real below this p-value (1 %)."""


def _finite(values) -> np.ndarray:
    return np.array([float(v) for v in values if v is not None and not isinstance(v, bool) and math.isfinite(v)])


def describe(values) -> dict:
    """{n, mean, sd, p99.7, min, max} of the non-null values; None figures when there are none."""
    v = _finite(values)
    if not len(v):
        return {"n": 0, "mean": None, "sd": None, f"p{PERCENTILE:g}": None, "min": None, "max": None}
    return {"n": int(len(v)), "mean": float(v.mean()), "sd": float(v.std(ddof=1)) if len(v) > 1 else None,
            f"p{PERCENTILE:g}": float(np.percentile(v, PERCENTILE)), "min": float(v.min()), "max": float(v.max())}


def summary(rows: list[dict], names) -> dict:
    """{name: describe(...)} for each of ``names`` over ``rows``."""
    return {n: describe([r.get(n) for r in rows]) for n in names}


def _rank(x: np.ndarray) -> np.ndarray:
    from scipy.stats import rankdata

    return rankdata(x)


def sensitivity(rows: list[dict], params: list[str], unordered: list[str], names) -> dict:
    """Spearman rho (and p) of each of ``params`` with each figure of ``names``; see the module.

    Returns {"method", "alpha", "parameters", "unordered", "figures": {name: {"rho": {p: rho},
    "p": {p: pvalue}, "effect": {p: SI}, "effect_rel": {p: fraction}, "r2_rank", "top"}},
    "ranking": [{"parameter", "leads", "mean_abs_rho", "max_abs_rho", "max_on"}]}; rho and the
    effects are None where a figure or parameter does not vary.
    """
    from scipy.stats import spearmanr

    figs: dict = {}
    for name in names:
        ok = [r for r in rows if r.get(name) is not None and not isinstance(r.get(name), bool)]
        y = np.array([float(r[name]) for r in ok])
        entry: dict = {"rho": dict.fromkeys(params), "p": dict.fromkeys(params), "effect": dict.fromkeys(params),
                       "effect_rel": dict.fromkeys(params), "r2_rank": None, "top": None}
        if len(y) < 3 or np.ptp(y) == 0 or not params:
            figs[name] = entry
            continue
        cols = []
        for p in params:
            x = np.array([float(r[p]) for r in ok])
            if np.ptp(x) == 0:
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = spearmanr(x, y)
            rho, pv = float(res.statistic), float(res.pvalue)
            entry["rho"][p] = rho if math.isfinite(rho) else None
            entry["p"][p] = pv if math.isfinite(pv) else None
            effect = float(np.polyfit(x, y, 1)[0] * x.std(ddof=1))
            entry["effect"][p] = effect
            entry["effect_rel"][p] = effect / abs(float(y.mean())) if y.mean() != 0 else None
            cols.append(_rank(x))
        if cols:
            entry["r2_rank"] = _r2(np.column_stack(cols), _rank(y))
        real = [(abs(entry["rho"][p]), p) for p in params
                if entry["rho"][p] is not None and entry["p"][p] is not None and entry["p"][p] < ALPHA]
        entry["top"] = max(real)[1] if real else None
        figs[name] = entry
    ranking = []
    for p in params:
        rhos = [(abs(f["rho"][p]), n) for n, f in figs.items() if f["rho"].get(p) is not None]
        leads = sum(f["top"] == p for f in figs.values())
        best = max(rhos) if rhos else (None, None)
        ranking.append({"parameter": p, "leads": leads,
                        "mean_abs_rho": float(np.mean([a for a, _ in rhos])) if rhos else None,
                        "max_abs_rho": best[0], "max_on": best[1]})
    ranking.sort(key=lambda e: (-e["leads"], -(e["mean_abs_rho"] or 0.0)))
    return {"method": "spearman", "alpha": ALPHA, "parameters": list(params), "unordered": list(unordered),
            "figures": figs, "ranking": ranking}


def _r2(X: np.ndarray, y: np.ndarray) -> float:
    """R^2 of the least-squares fit y ~ 1 + X."""
    A = np.column_stack([np.ones(len(y)), X])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    tot = y - y.mean()
    return float(min(1.0, max(0.0, 1.0 - (res @ res) / (tot @ tot))))  # in [0, 1] up to rounding
