"""The centre-of-mass reference of the dynamic walk: the linear inverted pendulum over
the footholds (no rclpy here). :class:`humanoid_primitives.core.balance.WalkReflex` walks
it for the ``dynamic_step`` primitive, re-planning whenever the scheduled steps change
and at every touchdown.

The quasi-static walk of :mod:`humanoid_primitives.core.gait` stops the centre of mass over
every support foot, and stopping it is what bounds its pace: a transfer of ``d`` metres in
``T`` seconds along a minimum-jerk path needs ``5.77 d / T²`` of deceleration at its end,
that is a centre of pressure ``5.77 d h / (g T²)`` beyond the centre of mass (``h`` its
height, 0.96 m): for the transfer's 0.15 m sideways 3.8 cm in 1.5 s, 5.9 cm in 1.2 s and
0.9 m in 0.3 s, while the sole's outer edge is 5.3 cm beyond the transfer's target.
Here the centre of mass never stops: the centre of pressure (ZMP) is planned to stay at
the support foot's sole centre in single support and to move to the next foot's in double
support, and the centre of mass is the bounded solution of the pendulum
``c̈ = ω² (c − p)``, ``ω = √(g/h)``, computed through its divergent component of motion
(DCM, Englsberger et al., "Three-dimensional bipedal walking control based on divergent
component of motion", IEEE T-RO 31(2), 2015) ``ξ = c + ċ/ω``, which obeys
``ξ̇ = ω (ξ − p)``: ``ξ`` backwards in time from its rest at the end, then ``c`` forwards
from the start (``ċ = ω (ξ − c)``, stable that way). After the last known step the
pressure goes to the middle of the feet: the reference comes to rest there unless more
steps are planned before.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from humanoid_primitives.core.dynamics import GRAVITY_MPS2
from humanoid_primitives.core.robot_model import SIDES, other_side

SETTLE_S = 0.8  # after the last known step the pressure reaches the middle of the feet in this


@dataclass(frozen=True)
class Footstep:
    """One half-step of the dynamic walk: the ``side`` foot lifts at ``lift_off`` (s) and
    lands with its sole centre at ``foothold`` ((2,) m) at ``touchdown`` (s, the end of the
    single support); the double support after it ends at ``end`` (s)."""

    side: str
    lift_off: float
    touchdown: float
    end: float
    foothold: np.ndarray


def next_foothold(feet: dict[str, np.ndarray], side: str, length_m: float) -> np.ndarray:
    """(2,) m: where the ``side`` foot's sole centre lands for a step ``length_m`` ahead of
    the other (support) foot, on its own line (``feet``: side -> (2,) m sole centres)."""
    return np.array([feet[other_side(side)][0] + length_m, feet[side][1]])


class LipmPattern:
    """The centre-of-mass reference from ``start`` (s) over ``footsteps`` (see the module text).

    ``soles``: side -> (2,) m, the sole centres where the feet stand at ``start`` (a foot
    in the air then: where it will land); ``com``, ``dcm``: (2,) m, the reference's centre
    of mass and DCM then (``dcm`` = ``com`` at rest), ``com_height_m`` above the soles. The
    pressure on the segment from ``start`` to the next key is shifted so that ξ starts at
    ``dcm``: the reference goes on without a jump from the one it replaces. Sampled every
    ``time_step`` s.
    """

    def __init__(
        self,
        soles: dict[str, np.ndarray],
        com: np.ndarray,
        com_height_m: float,
        start: float,
        footsteps: Iterable[Footstep],
        dcm: np.ndarray | None = None,
        settle_s: float = SETTLE_S,
        time_step: float = 0.001,
    ) -> None:
        for name, value in (("com_height_m", com_height_m), ("settle_s", settle_s), ("time_step", time_step)):
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if isinstance(start, bool) or not isinstance(start, int | float) or not math.isfinite(start):
            raise ValueError(f"start must be a finite time, got {start!r}")
        self.footsteps = tuple(footsteps)
        previous_end = -math.inf
        for k, step in enumerate(self.footsteps):
            if step.side not in SIDES:
                raise ValueError(f"footsteps[{k}].side must be one of {SIDES}, got {step.side!r}")
            times = (step.lift_off, step.touchdown, step.end)
            if (
                not all(math.isfinite(v) for v in times)
                or not previous_end - 1e-6 <= step.lift_off < step.touchdown <= step.end
            ):
                raise ValueError(f"footsteps[{k}]: times must follow each other, got {times} after {previous_end}")
            previous_end = step.end
        com = np.asarray(com, float)[:2].copy()
        dcm = com.copy() if dcm is None else np.asarray(dcm, float)[:2].copy()
        self.com_height_m = float(com_height_m)
        self.omega = math.sqrt(GRAVITY_MPS2 / com_height_m)
        self.start = float(start)
        feet = {side: np.asarray(soles[side], float)[:2].copy() for side in SIDES}
        keys: list[tuple[float, np.ndarray]] = []
        for step in self.footsteps:
            support = feet[other_side(step.side)].copy()
            keys += [(step.lift_off, support), (step.touchdown, support)]
            feet[step.side] = np.asarray(step.foothold, float)[:2].copy()
            keys.append((step.end, feet[step.side].copy()))
        self.end = max(previous_end, self.start) + settle_s
        keys.append((self.end, (feet["left"] + feet["right"]) / 2))
        self.footholds = feet  # where the feet end
        # The ZMP reference on a grid, ξ backwards from rest, c forwards from the start. ξ is
        # linear in the ZMP; the pressure is shifted on the first segment (weight 1 at the
        # start, 0 at the next key) so that ξ starts at ``dcm``.
        self.time_step = float(time_step)
        grid = np.arange(self.start, self.end + 3.0 / self.omega + 1.0, time_step)
        key_t = np.array([k[0] for k in keys])
        key_p = np.array([k[1] for k in keys])
        zmp = np.stack([np.interp(grid, key_t, key_p[:, i]) for i in range(2)], axis=1)
        next_key = key_t[key_t > self.start + 0.5 * time_step].min()
        first = np.clip(1.0 - (grid - self.start) / (next_key - self.start), 0.0, 1.0)
        free, first_dcm = self._dcm(zmp), self._dcm(first[:, None])
        shift = (dcm - free[0]) / first_dcm[0, 0]
        self.zmp = zmp + first[:, None] * shift
        self.dcm = free + first_dcm * shift
        # c forwards from the centre of mass, ξ taken at the middle of each sample
        middle = 0.5 * (self.dcm[:-1] + self.dcm[1:])
        decay = math.exp(-self.omega * time_step)
        position = np.empty_like(self.zmp)
        position[0] = com
        position[1:] = lfilter([1.0 - decay], [1.0, -decay], middle, axis=0, zi=decay * position[:1])[0]
        self.com = position
        self.com_velocity = self.omega * (self.dcm - position)
        self.com_acceleration = self.omega**2 * (position - self.zmp)

    def _dcm(self, zmp: np.ndarray) -> np.ndarray:
        """(k, m) m: ξ backwards from rest over a ZMP reference (k, m) sampled every
        :attr:`time_step`, exact for a ZMP held over each sample
        (``ξ[i] = p[i] + (ξ[i+1] − p[i]) e^(−ω dt)``, ``ξ[-1] = p[-1]``)."""
        decay = math.exp(-self.omega * self.time_step)
        backwards = zmp[::-1]
        return lfilter([1.0 - decay], [1.0, -decay], backwards, axis=0, zi=decay * backwards[:1])[0][::-1]

    def _row(self, t: float) -> int:
        return min(max(int(round((t - self.start) / self.time_step)), 0), len(self.zmp) - 1)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centre-of-mass position (2,) m, velocity m/s, acceleration m/s² at ``t`` (s);
        before the start as at the start, after the grid as at its end (at rest)."""
        row = self._row(t)
        return self.com[row].copy(), self.com_velocity[row].copy(), self.com_acceleration[row].copy()

    def dcm_at(self, t: float) -> np.ndarray:
        """(2,) m: the reference's DCM ξ at ``t``."""
        return self.dcm[self._row(t)].copy()

    def zmp_at(self, t: float) -> np.ndarray:
        """(2,) m: the planned centre of pressure at ``t``."""
        return self.zmp[self._row(t)].copy()
