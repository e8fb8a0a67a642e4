#!/usr/bin/python3
"""Grounds prompts in a recorded capture folder (nerfstudio transforms.json, e.g. what
`p2a-sim render` writes) on p2a-server, from Python: prints each prompt's answer and the ranked
grasps, and writes OUT/result.json (the GroundingResult as protobuf JSON with the proto's field
names, as `p2a ground` writes it). Exit codes: 0 done, 1 failed (the reason on stderr), 2 bad
arguments."""

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE_DIR = os.path.dirname(HERE)  # client/python
DEFAULT_STUBS = os.path.join(os.path.dirname(os.path.dirname(PACKAGE_DIR)), "build", "python")


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose options that take a value take the next argument whatever it starts with,
    as p2a's C++ parser and the Node example do: argparse alone reads a value such as the
    README's `-0.3,-0.3,0.2,0.3,0.3,0.8` as an option and fails with "expected one argument".
    No abbreviations (--work for --workspace), which neither of those takes either."""

    def __init__(self, **kwargs):
        super().__init__(allow_abbrev=False, **kwargs)
        self.value_options = set()

    def add_argument(self, *names, **kwargs):
        action = super().add_argument(*names, **kwargs)
        if action.nargs != 0:
            self.value_options.update(action.option_strings)
        return action

    def parse_known_args(self, args=None, namespace=None):
        # `--opt VALUE` as `--opt=VALUE`, which argparse never reads as an option.
        args = list(sys.argv[1:] if args is None else args)
        joined, i = [], 0
        while i < len(args):
            if args[i] in self.value_options and i + 1 < len(args):
                joined.append(f"{args[i]}={args[i + 1]}")
                i += 2
            else:
                joined.append(args[i])
                i += 1
        return super().parse_known_args(joined, namespace)


def parse_args(argv):
    p = ArgumentParser(
        prog="ground_dataset.py", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    # Value names as in the README's table and the Node example's help.
    p.add_argument("--server", required=True, metavar="HOST:PORT", help="the grounding server")
    p.add_argument("--dataset", required=True, metavar="DIR",
                   help="the capture folder (nerfstudio)")
    p.add_argument("--prompt", action="append", required=True, metavar="TEXT",
                   help="what to ground; repeat for up to 8 prompts")
    p.add_argument("--mode", choices=["rgbd", "rgb", "single-view"], metavar="M",
                   help="rgbd, rgb or single-view (default: rgbd where every frame has depth, "
                   "else rgb)")
    p.add_argument("--workspace", metavar="xmin,ymin,zmin,xmax,ymax,zmax",
                   help="the box to reconstruct, metres in W (default: from DIR/scenario.json)")
    p.add_argument("--simulated-scene", metavar="NAME", help="the simulated scene for the oracle "
                   "MLLM (default: from DIR/scenario.json)")
    p.add_argument("--out", default="out/ground-python", metavar="DIR",
                   help="where result.json goes, created (default: out/ground-python)")
    p.add_argument("--interval", type=float, default=0.0, metavar="S",
                   help="seconds between frames, a live scan's pace (default: 0)")
    p.add_argument("--stride", type=int, default=1, metavar="K",
                   help="send every K-th frame (default: 1)")
    p.add_argument("--max-frames", type=int, metavar="N", help="send at most N frames")
    p.add_argument("--split", default="train", metavar="S",
                   help="Blender folders: transforms_<S>.json (default: train)")
    p.add_argument("--max-grasps", type=int, metavar="N",
                   help="ranked grasps (default: the server's, 10)")
    p.add_argument("--max-modes", type=int, metavar="N",
                   help="relevant points per prompt (default: the server's, 3)")
    p.add_argument("--voxel-size", type=float, metavar="M",
                   help="RGB-D voxel edge, metres (default: the server's, 0.002)")
    p.add_argument("--top", type=int, default=5, metavar="N",
                   help="grasps printed per prompt (default: 5)")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the server (default: 10)")
    p.add_argument("--stubs", default=os.environ.get("P2A_PYTHON_STUBS", DEFAULT_STUBS),
                   metavar="DIR", help="folder of the stubs generated from proto/ "
                   "(default: $P2A_PYTHON_STUBS, else build/python)")
    args = p.parse_args(argv)
    if args.stride < 1:
        p.error(f"--stride: {args.stride} is not a positive integer")
    if args.max_frames is not None and args.max_frames < 1:
        p.error(f"--max-frames: {args.max_frames} is not a positive integer")
    if len(args.prompt) > 8:
        p.error(f"--prompt: {len(args.prompt)} given, at most 8")
    return args


def main(argv):
    args = parse_args(argv)
    sys.path[:0] = [args.stubs, PACKAGE_DIR]
    try:
        import point2act_client as p2a
        from google.protobuf import json_format
        from point2act.v1 import grounding_pb2
    except ImportError as e:
        print(f"error: {e} (--stubs {args.stubs})", file=sys.stderr)
        return 1

    options = grounding_pb2.GroundingOptions(stream_point_cloud=False)
    if args.max_grasps is not None:
        options.max_grasps = args.max_grasps
    if args.max_modes is not None:
        options.max_modes = args.max_modes
    if args.voxel_size is not None:
        options.voxel_size_m = args.voxel_size

    def show(event):
        kind = event.WhichOneof("event")
        if kind == "started":
            print(f"session {event.started.session_id} started", file=sys.stderr)
        elif kind == "points":
            print(f"[{event.time_s:7.2f} s] MLLM frame {event.points.frame_index}, prompt "
                  f"{event.points.prompt_index}: {len(event.points.points)} point(s)",
                  file=sys.stderr)
        elif kind == "error":
            print(f"[{event.time_s:7.2f} s] server: {event.error.message}", file=sys.stderr)

    try:
        capture = p2a.open_capture(args.dataset, split=args.split)
        indices = list(range(0, len(capture.frames), args.stride))[:args.max_frames]
        config = p2a.session_config(capture, args.prompt, mode=args.mode,
                                    workspace=args.workspace,
                                    simulated_scene=args.simulated_scene, options=options)
        with p2a.connect(args.server) as channel:
            grounded = p2a.ground_capture(channel, config, capture, frame_indices=indices,
                                          interval_s=args.interval,
                                          connect_timeout_s=args.connect_timeout, on_event=show)
    except (ValueError, p2a.GroundingError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1

    r = grounded.result
    print(f"session {r.session_id}: {r.frames_used} frames used, "
          f"{grounding_pb2.GroundingMode.Name(r.mode)}, {r.total_s:.2f} s from the first frame "
          "to the result")
    for p in r.prompts:
        print(f'prompt {p.prompt_index} "{p.prompt}"')
        if p.modes:
            a = p.modes[0].p_W
            print(f"  answer ({a.x:6.3f}, {a.y:6.3f}, {a.z:6.3f}) m, relevancy "
                  f"{p.modes[0].relevancy:.2f}, agreement {p.agreement:.2f} of the views")
        for rank, g in enumerate(p.grasp_indices[:args.top]):
            grasp = r.grasps[g]
            t = grasp.X_WG.translation
            print(f"  {rank + 1:4d}  quality {grasp.quality:.2f}  relevancy {grasp.relevancy:.2f}"
                  f"  contact ({t.x:6.3f}, {t.y:6.3f}, {t.z:6.3f}) m  width {grasp.width_m:.3f} m")
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "result.json")
    with open(path, "w", encoding="utf-8") as f:
        f.write(json_format.MessageToJson(r, preserving_proto_field_name=True,
                                          including_default_value_fields=True, indent=2))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
