"""Pictures of a program and of its run, drawn the way the paper draws each experiment.

    parts      which experiments a run holds (steps, moves, circle, star, sine, helix, sites)
    metrics    step response figures, contour error, min/max decimation: numbers, no drawing
    axes       shared axis habits: units, symlog with ticks, line and fault marks, travel
    steps      position against time with step, rise and settle marked (Figs. 8-10), the FFT
    paths      XY with the contour error magnified (Figs. 11, 12, 14), the helix's z
    series     position, velocity and error against time (sine, Fig. 13; back-and-forth, Fig. 15)
    wafer      the site map coloured by settle time, the worst site's settle in its window
    figure     ``plot_run``: the panels of every part of a run in one figure (``run --plot``)
    preview    ``plot_preview``: the planned path and its profiles against the limits
               (``check --plot``, ``compile --plot``), nothing simulated
    html, html_js  ``write_html``: the self-contained interactive report (``run --html``)

Nothing here is imported by the rest of the package: matplotlib and bokeh load only when a
picture is asked for.
"""

TRACE_POINTS = 500_000
"""Samples ``run --plot`` and ``--html`` keep (runner's trace_points): every sample of a run
of up to 100 s of plan at 5 kHz (programs/wafer.prog is 52 s of plan), every k-th of longer
ones. The plots reduce them to min/max per pixel bucket."""
