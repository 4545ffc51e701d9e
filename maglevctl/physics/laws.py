"""The motor laws (eq. 4, DQ commutation), written once for numpy arrays and for the kernel.

Plain arithmetic on its arguments, so the same function runs elementwise on numpy arrays
(physics.motor) and, compiled inline, on floats in the 5 kHz loop (sim.kernel). The sines,
cosines and exponentials are arguments: each caller evaluates them its own way (numpy's
ufuncs; the kernel's series for small angles).

Per motor k at (p_x, p_y) in the platen frame, platen pose (x, y, z, theta, psi, phi):

* position along the lateral axis in the stator frame: x + cos(phi) p_x - sin(phi) p_y for a
  motor pushing along x, y + sin(phi) p_x + cos(phi) p_y along y; the electrical angle is
  gamma1 times it;
* height of the platen at the motor: z + p_y theta - p_x psi (its air gap less the nominal
  gap, relative to the home height);
* eq. 4 with the gap law: [f_lat, f_z] = K Rot(a) [i_a, i_b], Rot(a) = [[c, s], [-s, c]],
  K = K_f e^(-gamma1 dgap);
* commutation, the inverse: [i_a, i_b] = Rot(a)^T [i_Q, i_D], so f_lat = K_f i_Q and
  f_z = K_f i_D at the nominal gap.
"""

from __future__ import annotations


def lateral_x(x, c, s, px, py):
    """Stator-frame x of a motor at (px, py) for platen x and c, s = cos, sin of phi (m)."""
    return x + c * px - s * py


def lateral_y(y, c, s, px, py):
    """Stator-frame y of a motor at (px, py) for platen y and c, s = cos, sin of phi (m)."""
    return y + s * px + c * py


def height_at(z, theta, psi, px, py):
    """Platen height (m) at the point (px, py) for small tilts theta, psi (rad)."""
    return z + py * theta - px * psi


def commutate(c, s, iq, i_d):
    """(i_a, i_b) = Rot(a)^T (i_Q, i_D) for c, s = cos, sin of the commutation angle a."""
    return c * iq - s * i_d, s * iq + c * i_d


def force(k, c, s, ia, ib):
    """(f_lat, f_z) = k Rot(a) (i_a, i_b) (eq. 4): k = K_f e^(-gamma1 dgap) (N/A), c, s of the
    true electrical angle a."""
    return k * (c * ia + s * ib), k * (-s * ia + c * ib)


def rotate(c, s, cd, sd):
    """(cos, sin) of a + d from c, s of a and cd, sd of d (angle addition)."""
    return c * cd - s * sd, s * cd + c * sd
