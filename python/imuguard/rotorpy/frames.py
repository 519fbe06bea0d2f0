"""RotorPy's frames and ours, converted in one place.

RotorPy: world z up (its x, y and z right-handed), body x forward, y left, z up (FLU),
quaternions ``[x, y, z, w]`` (scipy's order) rotating body to world, body rates in the body
frame, gravity ``[0, 0, -g]``, rotor speeds in rad/s, rotors ``r1 .. r4`` at ``rotor_pos``
spinning ``rotor_directions`` (yaw moment ``+dir k_m w^2`` about body z up).

imuguard: world NED, body FRD, Hamilton scalar-first quaternions (body to world), normalised
motor commands in [0, 1] in the PX4 quad-X order (front-right CCW, rear-left CCW, front-left
CW, rear-right CW), thrust ``C_L u^2``, the reaction torque of motors 1 and 2 about body z
down positive (``docs/conventions.md``).

The map is the rotation by pi about x, in the world and in the body alike:
``(x, y, z) -> (x, -y, -z)``. RotorPy's x is taken as north (and our x as forward), so its y
(left, west) becomes east and its z (up) becomes down. For a rotation ``R`` body to world
this is ``R_ned = F R_rotorpy F`` with ``F = diag(1, -1, -1)``; for a quaternion
``(w, x, y, z) -> (w, x, -y, -z)``.
"""

from __future__ import annotations

from typing import Mapping, Sequence, Tuple

import numpy as np

#: ``(x, y, z) -> (x, -y, -z)``: RotorPy's world (z up) to NED, and its body (FLU) to FRD;
#: the map is its own inverse.
FLIP = np.array([1.0, -1.0, -1.0])


def to_ned(v) -> np.ndarray:
    """World vectors (..., 3): RotorPy's z-up world to NED (and back: the map is an involution)."""
    return np.asarray(v, dtype=float) * FLIP


def to_frd(v) -> np.ndarray:
    """Body vectors (..., 3): RotorPy's FLU body to FRD (and back)."""
    return np.asarray(v, dtype=float) * FLIP


def quat_to_ned(q_xyzw) -> np.ndarray:
    """RotorPy's ``[x, y, z, w]`` body-to-world quaternions (..., 4) -> ours, scalar-first
    ``[w, x, y, z]`` body (FRD) to world (NED)."""
    q = np.asarray(q_xyzw, dtype=float)
    return np.stack([q[..., 3], q[..., 0], -q[..., 1], -q[..., 2]], axis=-1)


def quat_from_ned(q_wxyz) -> np.ndarray:
    """Ours, scalar-first ``[w, x, y, z]`` (..., 4) -> RotorPy's ``[x, y, z, w]``."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.stack([q[..., 1], -q[..., 2], -q[..., 3], q[..., 0]], axis=-1)


#: The PX4 quad-X motors: the signs of their (x, y) position in FRD and of their reaction
#: torque about body z down.
_PX4_QUAD_X = (((1, 1), 1), ((-1, -1), 1), ((1, -1), -1), ((-1, 1), -1))


def motor_order(rotor_pos: Mapping[str, Sequence[float]], rotor_directions: Sequence[float]) -> Tuple[int, ...]:
    """For each PX4 quad-X motor (1 to 4), the index of the RotorPy rotor that is it, found
    from the rotors' positions and spin directions (``rotor_pos`` in FLU, in RotorPy's rotor
    order; ``rotor_directions``). Raises ``ValueError`` when the vehicle is not a quad X whose
    spins match PX4's."""
    pos = [np.asarray(p, dtype=float) for p in rotor_pos.values()]
    dirs = [float(d) for d in rotor_directions]
    if len(pos) != 4 or len(dirs) != 4:
        raise ValueError(f"a quad X has 4 rotors, got {len(pos)} positions and {len(dirs)} directions")
    order = []
    for (sx, sy), torque in _PX4_QUAD_X:
        hits = [i for i, p in enumerate(pos)
                if np.sign(p[0]) == sx and np.sign(-p[1]) == sy and abs(abs(p[0]) - abs(p[1])) <= 1e-6 * abs(p[0])]
        if len(hits) != 1:
            raise ValueError("the rotors are not at the four diagonals of a quad X")
        i = hits[0]
        # RotorPy's yaw moment +dir k_m w^2 is about z up: about z down it is -dir.
        if np.sign(-dirs[i]) != torque:
            raise ValueError(f"rotor r{i + 1} spins the other way from PX4 quad-X motor {len(order) + 1}")
        order.append(i)
    return tuple(order)


def commands_from_speeds(speeds, order: Sequence[int], speed_max: float) -> np.ndarray:
    """RotorPy rotor speeds (..., 4) in rad/s, its rotor order -> our normalised commands in the
    PX4 order: ``u = w / w_max`` (so ``C_L = k_eta w_max^2``)."""
    s = np.asarray(speeds, dtype=float)
    return s[..., list(order)] / speed_max


def speeds_from_commands(u, order: Sequence[int], speed_max: float) -> np.ndarray:
    """Our normalised commands (..., 4) in the PX4 order -> RotorPy rotor speeds in rad/s, in
    its rotor order (the inverse of :func:`commands_from_speeds`)."""
    u = np.asarray(u, dtype=float)
    out = np.empty_like(u)
    out[..., list(order)] = u * speed_max
    return out


__all__ = ["FLIP", "to_ned", "to_frd", "quat_to_ned", "quat_from_ned", "motor_order", "commands_from_speeds",
           "speeds_from_commands"]
