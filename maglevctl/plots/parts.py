"""Which experiments a run holds, found from the statements its samples came from.

A statement's kind is its keyword: ``circle``, ``star``, ``sine``, ``helix`` are patterns;
``grid``, ``wafer``, ``sites`` and ``site`` are step-and-repeat sites. In a program that has
a pattern or sites, its moves and dwells only connect them and get no panels of their own.
A program of moves and dwells alone is a step experiment (Figs. 8-10) when every move is
shorter than STEP_MAX_M, and a long-move experiment (the back-and-forth of Fig. 15, the
travel scans of Fig. 12) otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KEYWORD_KIND = {"circle": "circle", "star": "star", "sine": "sine", "helix": "helix",
                "grid": "sites", "wafer": "sites", "sites": "sites", "site": "sites"}

STEP_MAX_M = 1e-3
"""Moves shorter than this (on x, y or z) are steps: the paper's are 50 nm to 20 um; its long
moves are 10 mm and more."""


@dataclass(frozen=True)
class Part:
    """One experiment of a run: ``kind`` (steps, moves, circle, star, sine, helix, sites), its
    statements (indices into RunResult.statements) and ``mask`` (n,) over the trace: its own
    samples, the automatic approach of a pattern left out."""

    kind: str
    stmts: tuple[int, ...]
    mask: np.ndarray


def keyword_kind(text: str) -> str:
    """The kind of one statement from its source text (``move``, ``dwell``, ... for the rest)."""
    word = text.split(None, 1)[0].lower() if text.strip() else ""
    return KEYWORD_KIND.get(word, word)


def parts_of(statements, trace: dict) -> list[Part]:
    """The parts of a run in the order they first run; [] for an empty trace.

    statements: ir.Statement tuple (their ``text``); trace: RunResult.trace (stmt, approach,
    ref). Statements of one kind form one part (two circles: one circle part).
    """
    if not trace or not len(trace.get("t", ())):
        return []
    stmt = trace["stmt"]
    first = {}
    for k in np.unique(stmt).tolist():
        if 0 <= k < len(statements):
            first[k] = int(np.argmax(stmt == k))
    order = sorted(first, key=first.get)
    kinds = {k: keyword_kind(statements[k].text) for k in order}
    patterns = [kinds[k] for k in order if kinds[k] in KEYWORD_KIND.values()]
    if not patterns:
        return [Part(_moves_kind(stmt, trace["ref"], [k for k in order if kinds[k] == "move"]), tuple(order),
                     np.ones(len(stmt), bool))]
    out = []
    for kind in dict.fromkeys(patterns):  # each kind once, in order of first appearance
        ks = tuple(k for k in order if kinds[k] == kind)
        out.append(Part(kind, ks, np.isin(stmt, ks) & ~trace["approach"].astype(bool)))
    return out


def _moves_kind(stmt, ref, moves) -> str:
    """"steps" when every move statement's samples span less than STEP_MAX_M on x, y and z."""
    span = max((float(np.ptp(ref[stmt == k, :3], axis=0).max()) for k in moves), default=0.0)
    return "steps" if span < STEP_MAX_M else "moves"
