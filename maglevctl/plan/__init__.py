"""The planner: motion IR -> piecewise jerk-limited trajectory -> 5 kHz setpoints.

``ptp`` plans straight line moves with ruckig.
"""
