"""Depth noise of a structured-light RGB-D sensor (Kinect v1 / PrimeSense class), so that
policies can be evaluated on depth that looks like a real camera's.

Two effects, both seeded through the caller's generator:

- **Axial noise growing with distance squared.**  Nguyen, Izadi and Lovell, "Modeling Kinect
  Sensor Noise for Improved 3D Reconstruction and Tracking" (3DIMPVT 2012), fit the standard
  deviation of depth along the ray as sigma_z(z) = 0.0012 + 0.0019 (z - 0.4)^2 m for surfaces
  turned less than about 60 degrees from the camera; Khoshelham and Elberink (Sensors 2012)
  derive the same z^2 growth from disparity quantisation.  Each valid pixel gets
  z + N(0, sigma_z(z)).
- **Missing pixels at depth edges.**  The projector and the IR camera sit a baseline apart,
  so next to a depth discontinuity the pattern is shadowed or too smeared to decode and the
  sensor reports no depth (Nguyen et al.; Khoshelham and Elberink).  A pixel within
  ``edge_width`` pixels of a jump larger than ``edge_jump`` between neighbours is dropped
  with probability ``edge_dropout``; dropped pixels read 0, as a sensor's invalid value.

Lateral noise (Nguyen et al.: about 0.8 px) and disparity quantisation steps are not
modelled.  The defaults are those papers' values; ``edge_jump`` (2 cm) and ``edge_width``
(2 px) are our choice for the width of the band seen on such sensors' edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DepthNoise:
    axial_base: float = 0.0012  # m (Nguyen et al. 2012)
    axial_quadratic: float = 0.0019  # m per m^2 (Nguyen et al. 2012)
    axial_offset: float = 0.4  # m, the sensor's near limit in the fit
    edge_jump: float = 0.02  # m between neighbouring pixels that makes an edge
    edge_width: int = 2  # px on each side of an edge
    edge_dropout: float = 1.0  # chance that a pixel in an edge band reads no depth

    def sigma(self, depth: np.ndarray) -> np.ndarray:
        """Standard deviation (m) of the axial noise at depth ``depth`` (m)."""
        return self.axial_base + self.axial_quadratic * (np.asarray(depth) - self.axial_offset) ** 2

    def edge_band(self, depth: np.ndarray) -> np.ndarray:
        """Pixels within ``edge_width`` of a depth jump (an invalid reading counts as far)."""
        far = np.where(depth > 0, depth, np.inf)
        with np.errstate(invalid="ignore"):  # inf - inf (background next to background) is no edge
            across = np.abs(np.diff(far, axis=1)) > self.edge_jump
            down = np.abs(np.diff(far, axis=0)) > self.edge_jump
        jump = np.zeros(depth.shape, bool)
        jump[:, 1:] |= across
        jump[:, :-1] |= across
        jump[1:, :] |= down
        jump[:-1, :] |= down
        band = jump.copy()
        for _ in range(self.edge_width):  # grow by one pixel in the four directions per round
            grown = band.copy()
            grown[1:] |= band[:-1]
            grown[:-1] |= band[1:]
            grown[:, 1:] |= band[:, :-1]
            grown[:, :-1] |= band[:, 1:]
            band = grown
        return band & (depth > 0)

    def apply(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A noisy copy of ``depth`` (m, 0 = no reading): axial noise, then edge dropout."""
        depth = np.asarray(depth, np.float32)
        valid = depth > 0
        noisy = np.where(valid, depth + rng.normal(size=depth.shape) * self.sigma(depth), 0.0)
        dropped = self.edge_band(depth) & (rng.random(depth.shape) < self.edge_dropout)
        return np.where(dropped | (noisy <= 0), 0.0, noisy).astype(np.float32)
