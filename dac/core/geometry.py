"""Angles, frames and the relative state (rho, theta, psi) of the pairwise model.

Conventions used everywhere in the package:

- positions in metres in a fixed east/north frame, headings in radians measured
  counter-clockwise from +x (east);
- a positive turn rate turns left (counter-clockwise);
- theta is the bearing of the intruder relative to the ownship heading, psi the intruder
  heading relative to the ownship heading, both wrapped to [0, 2pi).
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def wrap_2pi(angle):
    """Wrap angles (radians) to [0, 2pi)."""
    wrapped = np.mod(angle, TWO_PI)
    # np.mod can return exactly 2pi for tiny negative inputs through rounding
    return np.where(wrapped >= TWO_PI, 0.0, wrapped)


def wrap_pi(angle):
    """Wrap angles (radians) to [-pi, pi)."""
    return np.mod(np.asarray(angle) + np.pi, TWO_PI) - np.pi


def relative_state(own_xy, own_heading, own_speed, int_xy, int_heading, int_speed):
    """Pairwise states (n, 5) = [rho m, theta rad, psi rad, v_own m/s, v_int m/s].

    All inputs broadcast over a leading batch axis: positions (n, 2), the rest (n,).
    """
    own_xy = np.asarray(own_xy, dtype=float)
    int_xy = np.asarray(int_xy, dtype=float)
    d = int_xy - own_xy
    rho = np.hypot(d[..., 0], d[..., 1])
    bearing = np.arctan2(d[..., 1], d[..., 0])
    theta = wrap_2pi(bearing - own_heading)
    psi = wrap_2pi(np.asarray(int_heading) - own_heading)
    own_speed, int_speed = np.broadcast_arrays(own_speed, int_speed, rho)[:2]
    return np.stack([rho, theta, psi, own_speed, int_speed], axis=-1).astype(float)
