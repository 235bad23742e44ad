"""The paper's appendix (A1)-(A25), transcribed literally, as an independent check of J.

``sign_a19`` is the sign in front of the last term of (A19); the paper prints -1.
"""

import numpy as np


def appendix_jacobian(a, b, d, q, home_height, sign_a19=-1.0, erratum_2=True):
    s3 = np.sqrt(3.0)
    rho = a / s3
    px, py, pz = q[0], q[1], home_height + q[2]
    beta, gamma, delta = q[3:]
    sb, cb, sg, cg = np.sin(beta), np.cos(beta), np.sin(gamma), np.cos(gamma)

    def vertex(angle, sign):
        s, c = np.sin(angle), np.cos(angle)
        x = px + sign * rho * (sb * sg * s + cg * c)
        y = py + sign * rho * cb * s
        zc = cg if erratum_2 or sign < 0 else sg  # (A9) prints sin(gamma); (A12), (A15) cos(gamma)
        z = pz + sign * rho * (sb * zc * s - sg * c)
        return np.array([x, y, z])

    T1 = vertex(delta + np.pi / 3, +1.0)  # (A7)-(A9)
    T2 = vertex(delta, -1.0)  # (A10)-(A12)
    T3 = vertex(delta - np.pi / 3, +1.0)  # (A13)-(A15)
    # (A1)-(A6): base offsets subtracted from the vertex coordinates
    B = np.array([
        [d / (2 * s3) + b / s3, d / 2], [d / (2 * s3) - b / (2 * s3), d / 2 + b / 2],
        [-d / s3 - b / (2 * s3), b / 2], [-d / s3 - b / (2 * s3), -b / 2],
        [d / (2 * s3) - b / (2 * s3), -b / 2 - d / 2], [d / (2 * s3) + b / s3, -d / 2],
    ])
    T = [T1, T1, T2, T2, T3, T3]
    J = np.zeros((6, 6))
    for i in range(6):
        Ti = T[i]
        diff = np.array([Ti[0] - B[i, 0], Ti[1] - B[i, 1], Ti[2]])
        L = np.sqrt(diff @ diff)
        dLx, dLy, dLz = diff / L
        if i < 2:  # (A16)-(A18)
            j4 = (T1[1] - py) * (dLx * sg + dLz * cg) - dLy * rho * sb * np.sin(delta + np.pi / 3)
            j5 = (T1[2] - pz) * dLx - (T1[0] - px) * dLz
            j6 = (dLx * (T2[0] - T3[0]) + dLy * (T2[1] - T3[1]) + dLz * (T2[2] - T3[2])) / s3
        elif i < 4:  # (A19)-(A21)
            j4 = (T2[1] - py) * (dLx * sg + dLz * cg) + sign_a19 * dLy * rho * sb * np.sin(delta)
            j5 = (T2[2] - pz) * dLx - (T2[0] - px) * dLz
            j6 = (dLx * (T3[0] - T1[0]) + dLy * (T3[1] - T1[1]) + dLz * (T3[2] - T1[2])) / s3
        else:  # (A22)-(A24)
            j4 = (T3[1] - py) * (dLx * sg + dLz * cg) - dLy * rho * sb * np.sin(delta - np.pi / 3)
            j5 = (T3[2] - pz) * dLx - (T3[0] - px) * dLz
            j6 = (dLx * (T1[0] - T2[0]) + dLy * (T1[1] - T2[1]) + dLz * (T1[2] - T2[2])) / s3
        J[i] = [dLx, dLy, dLz, j4, j5, j6]  # (A25)
    return J
