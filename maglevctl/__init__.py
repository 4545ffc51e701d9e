"""maglevctl: motion programming and closed-loop simulation for a 6-DOF maglev positioner."""

__version__ = "0.1.0"
