#!/usr/bin/env python3
"""Writes the seed inputs of ground_stream_fuzzer (fuzz/ground_stream_fuzzer.cc).

Each seed is one Ground call: a flags byte (bit 0: the client never closes its side), then each
GroundRequest as a 2-byte little-endian length and its bytes. The requests are written in protobuf
text format and encoded by protoc --encode, so that only Python's standard library is needed; the
PNGs are written here with zlib.

  fuzz/make_ground_seeds.py [OUT_DIR]   (default: fuzz/corpus/ground_stream_fuzzer)
"""
import os
import struct
import subprocess
import sys
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WIDTH, HEIGHT = 32, 24


def png(color_type, bit_depth, rows):
    """A PNG of `rows` (each a bytes of one row's samples), no filter."""

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data +
                struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", WIDTH, HEIGHT, bit_depth, color_type, 0, 0, 0)
    raw = b"".join(b"\x00" + row for row in rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) +
            chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def color_png(shift):
    # A red disc (the "mug") in the middle on a grey gradient.
    rows = []
    for y in range(HEIGHT):
        row = bytearray()
        for x in range(WIDTH):
            if (x - WIDTH / 2) ** 2 + (y - HEIGHT / 2) ** 2 < 25:
                row += bytes((200, 30, 30))
            else:
                g = (x * 6 + y * 2 + shift) % 256
                row += bytes((g, g, g))
        rows.append(bytes(row))
    return png(2, 8, rows)


def depth_png(millimetres):
    # A plane `millimetres` in front of the camera, with a bump (the disc) 30 mm nearer.
    rows = []
    for y in range(HEIGHT):
        row = bytearray()
        for x in range(WIDTH):
            near = (x - WIDTH / 2) ** 2 + (y - HEIGHT / 2) ** 2 < 25
            row += struct.pack(">H", millimetres - (30 if near else 0))
        rows.append(bytes(row))
    return png(0, 16, rows)


def text_bytes(data):
    return '"' + "".join("\\%03o" % b for b in data) + '"'


CONFIG = """config {{
  prompts: "the red mug" {more_prompts}
  mode: {mode}
  intrinsics {{ width: 32 height: 24 fx: 30 fy: 30 cx: 16 cy: 12 }}
  workspace {{ min {{ x: -0.15 y: -0.15 z: 0.35 }} max {{ x: 0.15 y: 0.15 z: 0.65 }} }}
  options {{ voxel_size_m: 0.008 nerf_iterations: {iterations} max_modes: 2 }}
}}"""


def config(mode="GROUNDING_MODE_RGBD", more_prompts="", iterations=20):
    return CONFIG.format(mode=mode, more_prompts=more_prompts, iterations=iterations)


def frame(index, x_m, depth=True):
    depth_text = ("depth {{ png: {} metres_per_unit: 0.001 }}".format(
        text_bytes(depth_png(500))) if depth else "")
    return """frame {{
  index: {index} color: {color} {depth}
  X_WC {{ translation {{ x: {x} }} rotation {{ w: 1 }} }}
  capture_time_s: {t}
}}""".format(index=index, color=text_bytes(color_png(index * 40)), depth=depth_text, x=x_m,
             t=1000 + index)


END = "end {}"
EMPTY = ""


def encode(text):
    if not text:
        return b""
    return subprocess.run(
        ["protoc", "-I", os.path.join(ROOT, "proto"), "--encode=point2act.v1.GroundRequest",
         "point2act/v1/grounding.proto"],
        input=text.encode(), stdout=subprocess.PIPE, check=True, cwd=ROOT).stdout


def seed(requests, keep_open=False):
    out = bytearray([1 if keep_open else 0])
    for text in requests:
        data = encode(text)
        assert len(data) < 1 << 16
        out += struct.pack("<H", len(data)) + data
    return bytes(out)


SEEDS = {
    "rgbd_three_frames": seed([config(), frame(0, 0.0), frame(1, 0.05), frame(2, -0.05), END]),
    "rgbd_one_frame_two_prompts":
        seed([config(more_prompts='prompts: "the table"'), frame(0, 0.0), END]),
    "single_view": seed([config("GROUNDING_MODE_SINGLE_VIEW"), frame(0, 0.0), END]),
    "rgb_two_frames": seed([config("GROUNDING_MODE_RGB"), frame(0, 0.0, depth=False),
                            frame(1, 0.05, depth=False), END]),
    "frame_before_config": seed([frame(0, 0.0), config(), END]),
    "two_configs": seed([config(), config(), frame(0, 0.0), END]),
    "empty_request": seed([EMPTY]),
    "empty_request_in_session": seed([config(), EMPTY, frame(0, 0.0), END]),
    "frame_after_end": seed([config(), frame(0, 0.0), END, frame(1, 0.05), END]),
    "config_then_close": seed([config()]),
    "config_then_nothing": seed([config()], keep_open=True),
    "frame_without_end_open": seed([config(), frame(0, 0.0)], keep_open=True),
}


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        ROOT, "fuzz", "corpus", "ground_stream_fuzzer")
    os.makedirs(out_dir, exist_ok=True)
    for name, data in SEEDS.items():
        with open(os.path.join(out_dir, name + ".bin"), "wb") as f:
            f.write(data)


if __name__ == "__main__":
    main()
