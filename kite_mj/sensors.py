"""The five ground-measurable inputs of the paper's Table 1.

Readings, SI units, in this order (SENSOR_NAMES):
  0 total_tension        N    sum of the four line tensions
  1 tension_difference   N    (left lines) - (right lines)
  2 azimuth              rad  mean over the four lines of atan2(y, x) of the
                              line's direction from its ground anchor; 0 is
                              straight downwind, positive to the left (+y)
  3 elevation            rad  mean over the four lines of the angle above
                              the ground plane
  4 elevation_difference rad  rear-left minus rear-right line elevation
Tensions are MuJoCo's line limit forces (tendonlimitfrc sensors), angles come
from the line geometry at the ground (anchor to tether particle, as a line
angle sensor at the bar would see a taut line).

Each reading gets Gaussian noise of standard deviation NOISE_STD, drawn from
a seeded generator (the paper: "low level gaussian noise"; 2 % of each
reading's typical scale, SENSOR_SCALE in kite_mj.controllers).
"""

from __future__ import annotations

import math

import numba
import numpy as np

SENSOR_NAMES = ("total_tension", "tension_difference", "azimuth", "elevation", "elevation_difference")
# Standard deviations of the reading noise, in the units above.
NOISE_STD = np.array([6.0, 2.0, 0.02, 0.02, 0.002])


@numba.njit(cache=True, nogil=True)
def line_readings(qpos, sensordata, reference, tether, anchors, tension_adr, noise, noise_std, out):
    """Noisy Table 1 readings for N kites.

    qpos: (N, 3P); sensordata: (N, nsensor); reference: (P, 3) m;
    tether: (4,) int particle of each line (front_left, front_right,
    rear_left, rear_right); anchors: (4, 3) m; tension_adr: (4,) int;
    noise: (N, 5) standard normal draws; noise_std: (5,).
    out: (N, 5), overwritten with the readings (SI units above).
    """
    el_rear = np.empty(2)  # scratch, rewritten for every kite
    for i in range(qpos.shape[0]):
        total = 0.0
        diff = 0.0
        az = 0.0
        el = 0.0
        for j in range(4):
            t = sensordata[i, tension_adr[j]]
            total += t
            diff += t if j % 2 == 0 else -t
            p = tether[j]
            dx = reference[p, 0] + qpos[i, 3 * p] - anchors[j, 0]
            dy = reference[p, 1] + qpos[i, 3 * p + 1] - anchors[j, 1]
            dz = reference[p, 2] + qpos[i, 3 * p + 2] - anchors[j, 2]
            az += math.atan2(dy, dx)
            e = math.atan2(dz, math.sqrt(dx * dx + dy * dy))
            el += e
            if j >= 2:
                el_rear[j - 2] = e
        out[i, 0] = total
        out[i, 1] = diff
        out[i, 2] = az / 4.0
        out[i, 3] = el / 4.0
        out[i, 4] = el_rear[0] - el_rear[1]
        for k in range(5):
            out[i, k] += noise_std[k] * noise[i, k]
