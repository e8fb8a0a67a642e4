"""Point2Act's grounding API from Python: stream a capture folder to p2a-server and get the
grounding result (answers, ranked grasps). Needs the stubs generated from proto/ on sys.path
(the build's python/ folder: `cmake --build build --target p2a_python_stubs`)."""

try:
    import grpc  # noqa: F401
except ImportError as e:  # pragma: no cover
    raise ImportError("point2act_client needs gRPC for Python: apt-get install python3-grpcio "
                      f"python3-protobuf (scripts/setup installs them) ({e})") from e
try:
    from point2act.v1 import grounding_pb2  # noqa: F401 (checks the stubs are importable)
except ImportError as e:  # pragma: no cover - what a user sees without the generated stubs
    raise ImportError(
        "point2act_client needs the Python stubs generated from proto/ (point2act.v1.*_pb2) on "
        "sys.path: build them with `cmake --build build --target p2a_python_stubs` and add "
        f"build/python to PYTHONPATH ({e})") from e

from .dataset import Capture, DatasetError, FrameRecord, Intrinsics, open_capture
from .grounding import (GroundedCapture, GroundingError, connect, ground_capture,
                        ground_dataset, parse_workspace, session_config)

__all__ = [
    "Capture", "DatasetError", "FrameRecord", "Intrinsics", "open_capture", "GroundedCapture",
    "GroundingError", "connect", "ground_capture", "ground_dataset", "parse_workspace",
    "session_config",
]
