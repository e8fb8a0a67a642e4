"""Grounds a capture folder on p2a-server: one Ground call that sends the SessionConfig, each
frame in order (at a chosen pace), then EndOfCapture, and gathers the events as the C++ client
(client/lib/ground_capture.cc) does. Uses the stubs generated from proto/ (point2act.v1)."""

import os
import time
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence

import grpc
from google.protobuf import json_format

from point2act.v1 import grounding_pb2, grounding_pb2_grpc, scene_pb2, types_pb2

from .dataset import Capture, FrameRecord, open_capture

# 1280x720 PNG colour and 16-bit depth, with room to spare; a streamed point cloud passes the
# 4 MB default (the C++ client's limits).
MAX_SEND_BYTES = 16 << 20
MAX_RECEIVE_BYTES = 64 << 20

MODES = {
    "rgbd": grounding_pb2.GROUNDING_MODE_RGBD,
    "rgb": grounding_pb2.GROUNDING_MODE_RGB,
    "single-view": grounding_pb2.GROUNDING_MODE_SINGLE_VIEW,
}


class GroundingError(RuntimeError):
    """The session failed: `code` is the gRPC status code, the message the server's reason."""

    def __init__(self, code: grpc.StatusCode, message: str):
        super().__init__(f"{code.name}: {message}")
        self.code = code
        self.details = message


@dataclass
class GroundedCapture:
    """What a session produced: the result and what its events carried."""
    result: grounding_pb2.GroundingResult
    server_address: str = ""
    frames_sent: int = 0
    points: List[grounding_pb2.FramePoints] = field(default_factory=list)
    # The server's non-fatal errors: frames it refused, MLLM calls that failed.
    frame_errors: List[grounding_pb2.GroundingError] = field(default_factory=list)
    cloud_points: int = -1  # PointCloudReady's count; -1: no cloud (single-view mode)
    cloud_ply: bytes = b""  # the binary PLY, when options.stream_point_cloud was set


def connect(address: str) -> grpc.Channel:
    """A plaintext channel to the server at HOST:PORT (or any gRPC target name)."""
    return grpc.insecure_channel(address, options=[
        ("grpc.max_send_message_length", MAX_SEND_BYTES),
        ("grpc.max_receive_message_length", MAX_RECEIVE_BYTES),
    ])


def parse_workspace(text: str) -> types_pb2.Workspace:
    """'xmin,ymin,zmin,xmax,ymax,zmax' (metres in W) as a Workspace."""
    parts = text.split(",")
    try:
        v = [float(p) for p in parts]
    except ValueError:
        v = []
    if len(v) != 6:
        raise ValueError(f"workspace '{text}': expected six numbers xmin,ymin,zmin,xmax,ymax,zmax")
    if not all(v[i] < v[i + 3] for i in range(3)):
        raise ValueError(f"workspace '{text}': each min must be below its max")
    return types_pb2.Workspace(min=types_pb2.Vec3(x=v[0], y=v[1], z=v[2]),
                               max=types_pb2.Vec3(x=v[3], y=v[4], z=v[5]))


def _camera_proto(k) -> types_pb2.CameraIntrinsics:
    return types_pb2.CameraIntrinsics(width=k.width, height=k.height, fx=k.fx, fy=k.fy, cx=k.cx,
                                      cy=k.cy, k1=k.k1, k2=k.k2, p1=k.p1, p2=k.p2, k3=k.k3)


def _read(path: str) -> bytes:
    with open(path, "rb") as f:
        return f.read()


def _frame_proto(index: int, record: FrameRecord, with_depth: bool) -> grounding_pb2.Frame:
    """The frame as sent: the image files' bytes as they are (PNG or JPEG colour, 16-bit depth
    PNG with the data set's depth unit), the pose, the camera, stamped with the sending time."""
    frame = grounding_pb2.Frame(index=index, color=_read(record.color_path),
                                capture_time_s=time.time(),
                                intrinsics=_camera_proto(record.intrinsics))
    if with_depth:
        frame.depth.png = _read(record.depth_path)
        frame.depth.metres_per_unit = record.depth_metres_per_unit
    t, q = record.translation, record.quaternion_wxyz
    frame.X_WC.translation.x, frame.X_WC.translation.y, frame.X_WC.translation.z = t
    frame.X_WC.rotation.w, frame.X_WC.rotation.x, frame.X_WC.rotation.y, frame.X_WC.rotation.z = q
    return frame


def session_config(capture: Capture, prompts: Sequence[str], mode: Optional[str] = None,
                   workspace: Optional[str] = None, simulated_scene: Optional[str] = None,
                   options: Optional[grounding_pb2.GroundingOptions] = None,
                   session_id: str = "") -> grounding_pb2.SessionConfig:
    """The SessionConfig for a capture, as `p2a ground` builds it: mode rgbd where every frame
    has depth (else rgb), workspace and simulated scene from scenario.json unless given."""
    if not prompts:
        raise ValueError("prompts: empty; give at least one prompt")
    if len(prompts) > 8:
        raise ValueError(f"prompts: {len(prompts)} given, at most 8")
    mode = mode or ("rgbd" if capture.has_depth else "rgb")
    if mode not in MODES:
        raise ValueError(f"mode '{mode}' is not one of {', '.join(MODES)}")
    config = grounding_pb2.SessionConfig(prompts=list(prompts), mode=MODES[mode],
                                         session_id=session_id)
    scenario = None
    if capture.scenario_json is not None:
        scenario = scene_pb2.Scenario()
        try:
            json_format.Parse(capture.scenario_json, scenario, ignore_unknown_fields=True)
        except json_format.ParseError as e:
            raise ValueError(f"{capture.directory}/scenario.json is not a point2act.v1.Scenario "
                             f"JSON file: {e}") from None
    if workspace is not None:
        config.workspace.CopyFrom(parse_workspace(workspace))
    elif scenario is not None and scenario.scene.HasField("workspace"):
        config.workspace.CopyFrom(scenario.scene.workspace)
    else:
        raise ValueError(f"workspace is required for {capture.directory} (it has no "
                         "scenario.json to read it from): xmin,ymin,zmin,xmax,ymax,zmax metres")
    if simulated_scene is not None:
        config.simulated_scene = simulated_scene
    elif scenario is not None:
        config.simulated_scene = scenario.scene.name
    if options is not None:
        config.options.CopyFrom(options)
    return config


def ground_capture(channel: grpc.Channel, config: grounding_pb2.SessionConfig, capture: Capture,
                   frame_indices: Optional[Sequence[int]] = None, interval_s: float = 0.0,
                   connect_timeout_s: float = 10.0, timeout_s: Optional[float] = 600.0,
                   on_event: Optional[Callable[[grounding_pb2.GroundEvent], None]] = None
                   ) -> GroundedCapture:
    """Streams the capture's frames (all, or `frame_indices` in that order) on one session and
    returns what it produced. Raises ValueError for bad input before anything is sent, and
    GroundingError with the server's code and message when the session fails. The whole call
    ends with DEADLINE_EXCEEDED after timeout_s (None: never), whatever the server does."""
    indices = list(range(len(capture.frames))) if frame_indices is None else list(frame_indices)
    if not indices:
        raise ValueError(f"{capture.directory}: no frames to send")
    needs_depth = config.mode in (grounding_pb2.GROUNDING_MODE_RGBD,
                                  grounding_pb2.GROUNDING_MODE_SINGLE_VIEW)
    for i in indices:
        if not 0 <= i < len(capture.frames):
            raise ValueError(f"frame_indices: {i} is out of range; {capture.directory} has "
                             f"{len(capture.frames)} frames")
        if needs_depth and not capture.frames[i].depth_path:
            raise ValueError(f"{capture.directory}: frame '{capture.frames[i].frame_id}' has no "
                             f"depth, which mode "
                             f"{grounding_pb2.GroundingMode.Name(config.mode)} needs (an RGB-only "
                             "capture: use the rgb mode)")
    config = grounding_pb2.SessionConfig.FromString(config.SerializeToString())
    if not config.HasField("intrinsics"):
        config.intrinsics.CopyFrom(_camera_proto(capture.frames[indices[0]].intrinsics))
    try:
        grpc.channel_ready_future(channel).result(timeout=connect_timeout_s)
    except grpc.FutureTimeoutError:
        raise GroundingError(grpc.StatusCode.UNAVAILABLE,
                             f"grounding server not reachable within {connect_timeout_s:.1f} s"
                             ) from None

    out = GroundedCapture(result=grounding_pb2.GroundingResult())

    def requests():
        yield grounding_pb2.GroundRequest(config=config)
        start = time.monotonic()
        for n, i in enumerate(indices):
            if n > 0 and interval_s > 0:
                time.sleep(max(0.0, start + n * interval_s - time.monotonic()))
            yield grounding_pb2.GroundRequest(frame=_frame_proto(n, capture.frames[i],
                                                                 needs_depth))
            out.frames_sent += 1
        yield grounding_pb2.GroundRequest(end=grounding_pb2.EndOfCapture())

    stub = grounding_pb2_grpc.GroundingStub(channel)
    have_result = False
    fatal = None
    call = stub.Ground(requests(), timeout=timeout_s)
    try:
        for event in call:
            kind = event.WhichOneof("event")
            if kind == "started":
                out.server_address = event.started.server_address
            elif kind == "points":
                out.points.append(event.points)
            elif kind == "cloud_ready":
                out.cloud_points = event.cloud_ready.num_points
                out.cloud_ply = event.cloud_ready.ply
            elif kind == "result":
                out.result.CopyFrom(event.result)
                have_result = True
            elif kind == "error":
                if event.error.fatal:
                    fatal = event.error
                else:
                    out.frame_errors.append(event.error)
            if on_event is not None:
                on_event(event)
    except grpc.RpcError as e:
        raise GroundingError(e.code(), e.details() or "") from None
    if not have_result:
        message = fatal.message if fatal is not None else \
            "the server ended the session without a result"
        raise GroundingError(grpc.StatusCode.INTERNAL, message)
    return out


def ground_dataset(address: str, directory: str, prompts: Sequence[str], **kwargs
                   ) -> GroundedCapture:
    """The one-call helper: opens the capture folder, connects to the server at `address`,
    grounds `prompts` and returns the result. kwargs: mode, workspace, simulated_scene, options
    (a GroundingOptions), session_id (for the config); frame_indices, interval_s,
    connect_timeout_s, timeout_s, on_event (for the stream); split, skip_missing (the folder)."""
    open_args = {k: kwargs.pop(k) for k in ("split", "skip_missing") if k in kwargs}
    config_args = {k: kwargs.pop(k) for k in ("mode", "workspace", "simulated_scene", "options",
                                               "session_id") if k in kwargs}
    capture = open_capture(os.fspath(directory), **open_args)
    config = session_config(capture, prompts, **config_args)
    with connect(address) as channel:
        return ground_capture(channel, config, capture, **kwargs)
