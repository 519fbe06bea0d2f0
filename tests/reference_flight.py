"""A float64 numpy implementation of the 12-state model (docs/model.md) and a minimal
closed-loop flight generator.

It is written independently of the Rust core and serves the tests: the golden reference the
f32 core is compared against, and truth flights with a known state. It is *not* the simulator (rigid body with quaternions, sensors, attacks: that is
``imuguard.sim``'s job): the controller here sees the true state. NED/FRD, ZYX Euler, PX4
motor order."""

import numpy as np

S = 1 / np.sqrt(2)
GEOM = {
    "x": (np.array([[S, S], [-S, -S], [S, -S], [-S, S]]), np.array([1, 1, -1, -1.0])),
    "+": (np.array([[0, 1], [0, -1], [1, 0], [-1, 0.0]]), np.array([1, 1, -1, -1.0])),
}


def mixer(params):
    pos, spin = GEOM[params.layout]
    d = params.arm_length
    return np.array([np.ones(4), -pos[:, 1] * d, pos[:, 0] * d, spin])


def derivative(params, x, w):
    s = mixer(params) @ (w**2)
    phi, th, psi = x[6:9]
    p, q, r = x[9:12]
    cph, sph, cth, sth, cps, sps = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th), np.cos(psi), np.sin(psi)
    b3 = np.array([cps * sth * cph + sps * sph, sps * sth * cph - cps * sph, cth * cph])
    m, jx, jy, jz = params.mass, params.jx, params.jy, params.jz
    cl, cd = params.thrust_coeff, params.drag_torque_coeff
    acc = -cl * s[0] / m * b3 - params.linear_drag / m * x[3:6] + np.array([0, 0, params.gravity])
    a = sph * q + cph * r
    dx = np.empty(12)
    dx[0:3] = x[3:6]
    dx[3:6] = acc
    dx[6] = p + np.tan(th) * a
    dx[7] = cph * q - sph * r
    dx[8] = a / cth
    cr = getattr(params, "rotational_drag", 0.0)
    dx[9] = (jy - jz) / jx * q * r + cl * s[1] / jx - cr * p / jx
    dx[10] = (jz - jx) / jy * p * r + cl * s[2] / jy - cr * q / jy
    dx[11] = (jx - jy) / jz * p * q + cd * s[3] / jz - cr * r / jz
    return dx


def step(params, x, w, u, dt):
    """Motor lag (backward Euler) then one forward-Euler step; returns (x, w)."""
    w = w + dt / (params.motor_time_constant + dt) * (u - w)
    x = x + dt * derivative(params, x, w)
    x[8] = (x[8] + np.pi) % (2 * np.pi) - np.pi
    return x, w


def propagate(params, x0, u, dt=1e-3):
    x, w = np.array(x0, float), np.array(u[0], float)
    out = np.empty((len(u), 12))
    for k in range(len(u)):
        x, w = step(params, x, w, u[k], dt)
        out[k] = x
    return out


def allocate(params, thrust, torque):
    M = mixer(params)
    s = np.array([thrust / params.thrust_coeff, torque[0] / params.thrust_coeff,
                  torque[1] / params.thrust_coeff, torque[2] / params.drag_torque_coeff])
    w2 = np.linalg.solve(M, s)
    return np.sqrt(np.clip(w2, 0.0, 1.0))


def closed_loop(truth, n, amp=0.1, dt=1e-3):
    """Attitude PD (120 per rad, 14 per rad/s) tracking sinusoidal roll/pitch/yaw references
    of amplitude ``amp`` rad plus an altitude PD holding 1 m; the controller sees the truth.
    Returns (states after each tick (n, 12), commands (n, 4))."""
    x = np.zeros(12)
    x[2] = -1.0
    w = np.full(4, truth.hover_command())
    xs = np.empty((n, 12))
    us = np.empty((n, 4))
    J = np.array([truth.jx, truth.jy, truth.jz])
    for k in range(n):
        t = k * dt
        ref = amp * np.array([np.sin(2 * np.pi * 1.3 * t), np.sin(2 * np.pi * 0.9 * t),
                              2 * np.sin(2 * np.pi * 0.4 * t)])
        alpha = 120.0 * (ref - x[6:9]) - 14.0 * x[9:12]
        az = 6.0 * (-1.0 - x[2]) - 4.0 * x[5]
        thrust = truth.mass * (truth.gravity - az) / (np.cos(x[6]) * np.cos(x[7]))
        u = allocate(truth, thrust, J * alpha)
        x, w = step(truth, x, w, u, dt)
        xs[k] = x
        us[k] = u
    return xs, us
