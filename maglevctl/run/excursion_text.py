"""The text of an excursion past the soft range (sim/excursions.py), for check's errors and
run's report: 'predicted x reaches 60.0282 mm, 28.21 µm above the soft limit 60 mm'."""

from __future__ import annotations

from maglevctl.sim.excursions import NAMES, Excursion


def describe(x: Excursion, who: str) -> str:
    """'predicted x reaches 60.0108 mm, 10.8 µm above the soft limit 60 mm' (``who``: 'predicted'
    or 'true'), and the hard limit where it is passed too."""
    from maglevctl.units import ANGLE, LENGTH, apart, fmt

    dim = ANGLE if 3 <= x.quantity < 6 else LENGTH
    name = NAMES[x.quantity]
    f = lambda v, digits=None: fmt(v, dim, digits)  # noqa: E731
    text = (f"{who} {name} reaches {apart(lambda v, digits=None: f(v, digits or 6), x.value, x.soft)}, "
            f"{fmt(x.excess, dim)} {x.side} "
            f"the soft limit {f(x.soft) if x.soft else '0'}")
    if x.faults:
        text += f" and past the hard limit {fmt(x.hard, dim)} where the sensors lose the stage"
    return text

