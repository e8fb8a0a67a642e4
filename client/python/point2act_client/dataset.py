"""Reads a nerfstudio capture folder (transforms.json, or NeRF Blender's transforms_<split>.json)
as the C++ client does (common/io/dataset.cc): the images' bytes, the poses as X_WC in OpenCV
axes, the intrinsics in OpenCV's pixel convention, and scenario.json where `p2a-sim render`
wrote one. Errors name the file and the field."""

import json
import math
import os
import struct
from dataclasses import dataclass, field
from typing import List, Optional, Tuple


class DatasetError(ValueError):
    """A capture folder that cannot be read; the message names the file and the field."""


@dataclass
class Intrinsics:
    """Pinhole intrinsics in pixels, OpenCV's convention (the top-left pixel's centre is 0, 0)."""
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0


@dataclass
class FrameRecord:
    """One view of a capture: where its images are, its camera and pose (X_WC, OpenCV axes)."""
    frame_id: str
    color_path: str
    depth_path: Optional[str]
    depth_metres_per_unit: float
    intrinsics: Intrinsics
    translation: Tuple[float, float, float]
    quaternion_wxyz: Tuple[float, float, float, float]
    timestamp_s: float


@dataclass
class Capture:
    """A capture folder: its frames in order, and scenario.json's content where there is one."""
    directory: str
    frames: List[FrameRecord] = field(default_factory=list)
    scenario_json: Optional[str] = None

    @property
    def has_depth(self) -> bool:
        return bool(self.frames) and all(f.depth_path for f in self.frames)


def _f32(value: float) -> float:
    """The value as the C++ reader keeps it (float), so that both clients send the same camera."""
    return struct.unpack("f", struct.pack("f", value))[0]


def _number(frame: dict, top: dict, key: str, fallback: float) -> float:
    """A per-frame value, else the top-level one, else `fallback` (nerfstudio's layout)."""
    for source in (frame, top):
        value = source.get(key)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    return fallback


def _png_size(path: str) -> Optional[Tuple[int, int]]:
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) == 24 and head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
        return struct.unpack(">II", head[16:24])
    return None


def quaternion_from_rotation(r: List[List[float]]) -> Tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix, with Eigen's algorithm (the C++ client's), normalised."""
    trace = r[0][0] + r[1][1] + r[2][2]
    if trace > 0:
        t = math.sqrt(trace + 1.0)
        w = 0.5 * t
        t = 0.5 / t
        q = [w, (r[2][1] - r[1][2]) * t, (r[0][2] - r[2][0]) * t, (r[1][0] - r[0][1]) * t]
    else:
        i = 0
        if r[1][1] > r[0][0]:
            i = 1
        if r[2][2] > r[i][i]:
            i = 2
        j = (i + 1) % 3
        k = (j + 1) % 3
        t = math.sqrt(r[i][i] - r[j][j] - r[k][k] + 1.0)
        q = [0.0, 0.0, 0.0, 0.0]
        q[1 + i] = 0.5 * t
        t = 0.5 / t
        q[0] = (r[k][j] - r[j][k]) * t
        q[1 + j] = (r[j][i] + r[i][j]) * t
        q[1 + k] = (r[k][i] + r[i][k]) * t
    norm = math.sqrt(sum(c * c for c in q))
    return tuple(c / norm for c in q)


def pose_from_opengl(matrix, where: str):
    """X_WC (translation, quaternion) of a nerfstudio transform_matrix: camera-to-world with
    OpenGL axes (x right, y up, z back), turned to OpenCV axes (y down, z forward)."""
    if (not isinstance(matrix, list) or len(matrix) != 4 or
            any(not isinstance(row, list) or len(row) != 4 for row in matrix)):
        raise DatasetError(f"{where}.transform_matrix must be a 4x4 array")
    try:
        m = [[float(v) for v in row] for row in matrix]
    except (TypeError, ValueError):
        raise DatasetError(f"{where}.transform_matrix must hold numbers") from None
    if not all(math.isfinite(v) for row in m for v in row):
        raise DatasetError(f"{where}.transform_matrix has non-finite entries")
    if max(abs(a - b) for a, b in zip(m[3], (0.0, 0.0, 0.0, 1.0))) > 1e-6:
        raise DatasetError(f"{where}.transform_matrix: last row is {m[3]}, expected [0, 0, 0, 1]")
    # OpenGL camera axes to OpenCV's: flip y and z (the second and third columns).
    r = [[m[i][0], -m[i][1], -m[i][2]] for i in range(3)]
    error = max(abs(sum(r[k][i] * r[k][j] for k in range(3)) - (1.0 if i == j else 0.0))
                for i in range(3) for j in range(3))
    det = (r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
           r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
           r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]))
    if error > 1e-3 or det <= 0:
        raise DatasetError(f"{where}.transform_matrix: the rotation block is not a rotation "
                           f"(R^T R is {error:.3g} off the identity, determinant {det:.3g})")
    return (m[0][3], m[1][3], m[2][3]), quaternion_from_rotation(r)


def open_capture(directory: str, split: str = "train", skip_missing: bool = False) -> Capture:
    """Opens a nerfstudio / Blender capture folder. Raises DatasetError naming what is wrong."""
    if not os.path.isdir(directory):
        raise DatasetError(f"data set folder {directory} does not exist")
    path = os.path.join(directory, "transforms.json")
    if not os.path.exists(path):
        path = os.path.join(directory, f"transforms_{split}.json")
    if not os.path.exists(path):
        raise DatasetError(f"{directory}: not a nerfstudio data set (no transforms.json or "
                           f"transforms_{split}.json); this client reads nerfstudio folders, "
                           "`p2a dataset export` turns the other formats into one")
    try:
        with open(path, encoding="utf-8") as f:
            top = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        raise DatasetError(f"{path} is not valid JSON: {e}") from None
    if not isinstance(top, dict) or not isinstance(top.get("frames"), list):
        raise DatasetError(f"{path}: field frames must be an array")
    depth_scale = _number({}, top, "depth_unit_scale_factor", 1e-3)
    if not depth_scale > 0:
        raise DatasetError(f"{path}: depth_unit_scale_factor {depth_scale} is not positive")
    capture = Capture(directory=directory)
    for i, f in enumerate(top["frames"]):
        where = f"{path}: frames[{i}]"
        if not isinstance(f, dict) or not isinstance(f.get("file_path"), str):
            raise DatasetError(f"{where}.file_path must be a string")
        color_path = os.path.join(directory, f["file_path"])
        if not os.path.splitext(color_path)[1]:
            color_path += ".png"  # Blender files omit it
        if not os.path.exists(color_path):
            if skip_missing:
                continue
            raise DatasetError(f"{where}: missing image {color_path}")
        depth_path = None
        if isinstance(f.get("depth_file_path"), str):
            depth_path = os.path.join(directory, f["depth_file_path"])
            if not os.path.exists(depth_path):
                raise DatasetError(f"{where}: missing depth image {depth_path}")
        translation, quaternion = pose_from_opengl(f.get("transform_matrix"), where)
        w, h = _number(f, top, "w", 0), _number(f, top, "h", 0)
        if w <= 0 or h <= 0:
            size = _png_size(color_path)
            if size is None:
                raise DatasetError(f"{where}: needs w and h (or a PNG image to read them from)")
            w, h = size
        fx, fy = _number(f, top, "fl_x", 0), _number(f, top, "fl_y", 0)
        if fx <= 0:
            angle_x = _number(f, top, "camera_angle_x", 0)
            if angle_x <= 0:
                raise DatasetError(f"{where}: needs fl_x or camera_angle_x")
            fx = 0.5 * w / math.tan(0.5 * angle_x)
        if fy <= 0:
            fy = fx
        intrinsics = Intrinsics(
            width=int(w), height=int(h), fx=_f32(fx), fy=_f32(fy),
            # nerfstudio's pixel centres sit at +0.5; OpenCV's at integers.
            cx=_f32(_number(f, top, "cx", 0.5 * w) - 0.5),
            cy=_f32(_number(f, top, "cy", 0.5 * h) - 0.5),
            k1=_f32(_number(f, top, "k1", 0)), k2=_f32(_number(f, top, "k2", 0)),
            p1=_f32(_number(f, top, "p1", 0)), p2=_f32(_number(f, top, "p2", 0)),
            k3=_f32(_number(f, top, "k3", 0)))
        capture.frames.append(FrameRecord(
            frame_id=os.path.splitext(os.path.basename(color_path))[0], color_path=color_path,
            depth_path=depth_path, depth_metres_per_unit=depth_scale, intrinsics=intrinsics,
            translation=translation, quaternion_wxyz=quaternion,
            timestamp_s=_number(f, top, "timestamp", float(i))))
    if not capture.frames:
        raise DatasetError(f"{directory}: data set has no frames")
    scenario_path = os.path.join(directory, "scenario.json")
    if os.path.exists(scenario_path):
        with open(scenario_path, encoding="utf-8") as f:
            capture.scenario_json = f.read()
    return capture
