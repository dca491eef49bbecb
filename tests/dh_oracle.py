"""Standard DH forward kinematics as the textbook writes it, one 4x4 matrix product a
link: the oracle for the compiled chain and its NumPy twin, which expand the products."""

import numpy as np


def dh_link(theta, d, a, alpha):
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)``."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0, sa, ca, d], [0, 0, 0, 1.0]])


def dh_fk(rb, q):
    """The tool frames (N, 4, 4) of ``rb`` at joints ``q`` (N, n): base, links, tool."""
    out = []
    for qq in np.atleast_2d(q):
        t = rb.base.copy()
        for k in range(rb.n_joints):
            th = rb.theta_offset[k] + (0.0 if rb.prismatic[k] else qq[k])
            d = rb.d[k] + (qq[k] if rb.prismatic[k] else 0.0)
            t = t @ dh_link(th, d, rb.a[k], rb.alpha[k])
        tool = np.eye(4)
        tool[:3, :3], tool[:3, 3] = rb.tool_rotation, rb.tool
        out.append(t @ tool)
    return np.array(out)
