"""Unit tests of the Python client's capture reader and config: pose conventions, intrinsics and
the errors for bad folders (no server needed)."""

import json
import math
import os
import tempfile
import unittest

import point2act_client as p2a
from point2act.v1 import grounding_pb2

PNG_1x1 = bytes.fromhex("89504e470d0a1a0a0000000d4948445200000001000000010802000000907753de"
                        "0000000c4944415408d763f8ffff3f0005fe02fea7d6a0a90000000049454e44ae426082")


def write_capture(directory, frames, scenario=None, **top):
    os.makedirs(os.path.join(directory, "images"), exist_ok=True)
    with open(os.path.join(directory, "images", "a.png"), "wb") as f:
        f.write(PNG_1x1)
    with open(os.path.join(directory, "transforms.json"), "w") as f:
        json.dump(dict(top, frames=frames), f)
    if scenario is not None:
        with open(os.path.join(directory, "scenario.json"), "w") as f:
            json.dump(scenario, f)


IDENTITY = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


class DatasetTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp()

    def test_quaternion_of_a_quarter_turn_about_z(self):
        q = p2a.dataset.quaternion_from_rotation([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
        for got, want in zip(q, (math.sqrt(0.5), 0, 0, math.sqrt(0.5))):
            self.assertAlmostEqual(got, want, places=15)

    def test_quaternion_of_a_half_turn_takes_the_largest_diagonal(self):
        q = p2a.dataset.quaternion_from_rotation([[-1, 0, 0], [0, 1, 0], [0, 0, -1]])
        self.assertEqual(tuple(abs(c) for c in q), (0.0, 0.0, 1.0, 0.0))

    def test_opengl_camera_looks_down_minus_z(self):
        # An OpenGL camera at the identity looks along -z with y up: in OpenCV axes (z forward,
        # y down) that is a half turn about x.
        t, q = p2a.dataset.pose_from_opengl(
            [[1, 0, 0, 0.5], [0, 1, 0, -0.25], [0, 0, 1, 2], [0, 0, 0, 1]], "f")
        self.assertEqual(t, (0.5, -0.25, 2.0))
        self.assertEqual(tuple(abs(c) for c in q), (0.0, 1.0, 0.0, 0.0))

    def test_frame_fields_as_the_cpp_reader_reads_them(self):
        write_capture(self.dir, [{"file_path": "images/a.png", "transform_matrix": IDENTITY,
                                  "fl_x": 462.1, "cx": 320.5, "cy": 180.5}],
                      w=640, h=360, depth_unit_scale_factor=0.001)
        capture = p2a.open_capture(self.dir)
        k = capture.frames[0].intrinsics
        self.assertEqual((k.width, k.height, k.cx, k.cy), (640, 360, 320.0, 180.0))
        self.assertNotEqual(k.fx, 462.1)  # rounded to float32, as the C++ reader keeps it
        self.assertAlmostEqual(k.fx, 462.1, places=4)
        self.assertEqual(k.fy, k.fx)
        self.assertFalse(capture.has_depth)
        self.assertEqual(capture.frames[0].frame_id, "a")

    def test_size_from_the_png_when_w_and_h_are_absent(self):
        write_capture(self.dir, [{"file_path": "images/a", "transform_matrix": IDENTITY,
                                  "camera_angle_x": 1.0}])
        k = p2a.open_capture(self.dir).frames[0].intrinsics
        self.assertEqual((k.width, k.height), (1, 1))

    def test_errors_name_the_file_and_the_field(self):
        cases = [
            ([{"file_path": "images/a.png", "transform_matrix": [[2, 0, 0, 0], [0, 1, 0, 0],
                                                                 [0, 0, 1, 0], [0, 0, 0, 1]],
               "fl_x": 1}], "frames[0].transform_matrix: the rotation block is not a rotation"),
            ([{"file_path": "images/a.png", "transform_matrix": [[1, 0, 0]], "fl_x": 1}],
             "frames[0].transform_matrix must be a 4x4 array"),
            ([{"file_path": "images/b.png", "transform_matrix": IDENTITY, "fl_x": 1}],
             "frames[0]: missing image"),
            ([{"file_path": "images/a.png", "transform_matrix": IDENTITY}],
             "frames[0]: needs fl_x or camera_angle_x"),
            ([{"transform_matrix": IDENTITY}], "frames[0].file_path must be a string"),
        ]
        for frames, message in cases:
            write_capture(self.dir, frames)
            with self.assertRaises(p2a.DatasetError) as e:
                p2a.open_capture(self.dir)
            self.assertIn(message, str(e.exception))
            self.assertIn("transforms.json", str(e.exception))

    def test_a_folder_that_is_not_a_capture(self):
        with self.assertRaisesRegex(p2a.DatasetError, "does not exist"):
            p2a.open_capture(os.path.join(self.dir, "nothing"))
        with self.assertRaisesRegex(p2a.DatasetError, "not a nerfstudio data set"):
            p2a.open_capture(self.dir)

    def test_config_from_scenario_json(self):
        write_capture(self.dir, [{"file_path": "images/a.png", "transform_matrix": IDENTITY,
                                  "fl_x": 1}],
                      scenario={"scene": {"name": "breakfast_table", "workspace": {
                          "min": {"x": 0.2, "y": -0.25, "z": 0}, "max": {"x": 0.7, "y": 0.25,
                                                                      "z": 0.3}}}})
        capture = p2a.open_capture(self.dir)
        config = p2a.session_config(capture, ["the mug"])
        self.assertEqual(config.mode, grounding_pb2.GROUNDING_MODE_RGB)  # no depth
        self.assertEqual(config.simulated_scene, "breakfast_table")
        self.assertEqual(config.workspace.max.z, 0.3)
        config = p2a.session_config(capture, ["the mug"], workspace="0,0,0,1,1,1",
                                    simulated_scene="")
        self.assertEqual((config.workspace.max.x, config.simulated_scene), (1.0, ""))

    def test_config_errors(self):
        write_capture(self.dir, [{"file_path": "images/a.png", "transform_matrix": IDENTITY,
                                  "fl_x": 1}])
        capture = p2a.open_capture(self.dir)
        with self.assertRaisesRegex(ValueError, "workspace is required"):
            p2a.session_config(capture, ["the mug"])
        with self.assertRaisesRegex(ValueError, "prompts: empty"):
            p2a.session_config(capture, [], workspace="0,0,0,1,1,1")
        with self.assertRaisesRegex(ValueError, "each min must be below its max"):
            p2a.session_config(capture, ["x"], workspace="0,0,0,1,-1,1")
        with self.assertRaisesRegex(ValueError, "mode 'depth' is not one of"):
            p2a.session_config(capture, ["x"], workspace="0,0,0,1,1,1", mode="depth")
        config = p2a.session_config(capture, ["x"], workspace="0,0,0,1,1,1", mode="rgbd")
        with self.assertRaisesRegex(ValueError, "has no depth, which mode GROUNDING_MODE_RGBD"):
            p2a.ground_capture(None, config, capture)


if __name__ == "__main__":
    unittest.main()
