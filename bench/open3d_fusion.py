#!/usr/bin/python3
"""Open3D's ScalableTSDFVolume on frames written by `p2a-bench fusion`, for the speed ratio.

Usage: open3d_fusion.py DIR VOXEL_M TRUNC_M MAX_DEPTH_M REPEATS
DIR holds frames.json (intrinsics, world-to-camera extrinsics) and color_NN.png / depth_NN.png.
Prints one JSON line: {"open3d_ms": median milliseconds to integrate all frames}.
"""
import json
import sys
import time

import open3d as o3d


def main():
    folder, voxel, trunc, max_depth, repeats = sys.argv[1:6]
    meta = json.load(open(f"{folder}/frames.json"))
    frames = []
    for f in meta["frames"]:
        color = o3d.io.read_image(f"{folder}/{f['color']}")
        depth = o3d.io.read_image(f"{folder}/{f['depth']}")
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            color, depth, depth_scale=1000.0, depth_trunc=float(max_depth),
            convert_rgb_to_intensity=False)
        k = f["intrinsics"]
        intrinsic = o3d.camera.PinholeCameraIntrinsic(k["w"], k["h"], k["fx"], k["fy"], k["cx"],
                                                      k["cy"])
        frames.append((rgbd, intrinsic, f["extrinsic"]))
    times = []
    for _ in range(int(repeats) + 1):
        volume = o3d.pipelines.integration.ScalableTSDFVolume(
            voxel_length=float(voxel), sdf_trunc=float(trunc),
            color_type=o3d.pipelines.integration.TSDFVolumeColorType.RGB8)
        start = time.perf_counter()
        for rgbd, intrinsic, extrinsic in frames:
            volume.integrate(rgbd, intrinsic, extrinsic)
        times.append((time.perf_counter() - start) * 1e3)
    times = sorted(times[1:])  # the first run warms up
    print(json.dumps({"open3d_ms": times[len(times) // 2], "open3d_version": o3d.__version__}))


if __name__ == "__main__":
    main()
