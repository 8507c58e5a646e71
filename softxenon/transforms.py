"""Matrix builders, as glm names them.  Conventions: right-handed, y up, column vectors
(``clip = projection @ view @ model @ [x, y, z, 1]``), clip z in [-w, w] (OpenGL).

All matrices are float64 numpy arrays of shape (4, 4); the pipeline converts where needed.
"""

from __future__ import annotations

import math

import numpy as np


def translate(t) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def scale(s) -> np.ndarray:
    s = np.broadcast_to(np.asarray(s, dtype=np.float64), (3,))
    return np.diag([s[0], s[1], s[2], 1.0])


def rotate_x(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rotate_y(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def rotate_z(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def model_matrix(position, rotation, scale_xyz) -> np.ndarray:
    """model = T * Rz * Ry * Rx * S: scale first, then rotate about x, y, z, then place."""
    rx, ry, rz = rotation
    return translate(position) @ rotate_z(rz) @ rotate_y(ry) @ rotate_x(rx) @ scale(scale_xyz)


def normal_matrix(model: np.ndarray) -> np.ndarray:
    """Inverse-transpose of the model's upper 3x3: keeps normals perpendicular under
    non-uniform scale.  A singular model (scale 0) gives the zero matrix, not NaNs."""
    m3 = model[:3, :3]
    if abs(np.linalg.det(m3)) < 1e-300:
        return np.zeros((3, 3))
    return np.linalg.inv(m3).T


def cross3(a, b) -> np.ndarray:
    """a x b of two 3-vectors, without np.cross's overhead (the viewer's camera needs it
    every frame; docs/performance.md)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]],
                    dtype=np.float64)


def look_at(eye, target, up) -> np.ndarray:
    """glm::lookAt: the camera sits at ``eye`` and looks down its -z axis at ``target``."""
    eye = np.asarray(eye, dtype=np.float64)
    f = np.asarray(target, dtype=np.float64) - eye
    f /= np.linalg.norm(f)
    s = cross3(f, np.asarray(up, dtype=np.float64))
    s /= np.linalg.norm(s)
    u = cross3(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_degrees: float, aspect: float, near: float, far: float) -> np.ndarray:
    """glm::perspective (OpenGL clip z in [-w, w]): near maps to z/w = -1, far to +1."""
    f = 1.0 / math.tan(math.radians(fov_y_degrees) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m
