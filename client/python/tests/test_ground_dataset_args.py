"""The Python example's command line, which must parse as p2a's C++ parser does: an option that
takes a value takes the next argument whatever it starts with, and --opt=value works too."""

import contextlib
import importlib.util
import io
import os
import unittest

import point2act_client as p2a

EXAMPLE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples",
                       "ground_dataset.py")
spec = importlib.util.spec_from_file_location("ground_dataset", EXAMPLE)
ground_dataset = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ground_dataset)

REQUIRED = ["--server", "127.0.0.1:50051", "--dataset", "scan", "--prompt", "the cardboard bin"]
# docs/CLIENTS.md's `p2a ground` example on a real capture.
README_WORKSPACE = "-0.3,-0.3,0.2,0.3,0.3,0.8"


def parse(*argv):
    return ground_dataset.parse_args(REQUIRED + list(argv))


class ArgumentsTest(unittest.TestCase):
    def exit_output(self, argv, code):
        """What parse_args(argv) printed on stdout and stderr before exiting with `code`."""
        out = io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            with self.assertRaises(SystemExit) as e:
                ground_dataset.parse_args(argv)
        self.assertEqual(e.exception.code, code, out.getvalue())
        return out.getvalue()

    def usage_error(self, *argv):
        return self.exit_output(REQUIRED + list(argv), 2)

    def test_readme_workspace_both_ways(self):
        for argv in (["--workspace", README_WORKSPACE], [f"--workspace={README_WORKSPACE}"]):
            with self.subTest(argv=argv):
                args = parse(*argv)
                self.assertEqual(args.workspace, README_WORKSPACE)
                w = p2a.parse_workspace(args.workspace)
                got = [w.min.x, w.min.y, w.min.z, w.max.x, w.max.y, w.max.z]
                for g, want in zip(got, (-0.3, -0.3, 0.2, 0.3, 0.3, 0.8), strict=True):
                    self.assertAlmostEqual(g, want, places=6)

    def test_a_value_may_start_with_a_dash(self):
        self.assertEqual(parse("--interval", "-1").interval, -1.0)
        self.assertEqual(parse("--voxel-size", "-.5").voxel_size, -0.5)
        # Read as --max-frames's value, then refused for what it is, not as a missing value.
        self.assertIn("--max-frames: -1 is not a positive integer",
                      self.usage_error("--max-frames", "-1"))
        # As in p2a: the next argument is the value whatever it is.
        self.assertEqual(parse("--prompt", "-the lid").prompt, ["the cardboard bin", "-the lid"])
        self.assertEqual(parse("--out=--x").out, "--x")

    def test_no_abbreviations(self):
        self.assertIn("unrecognized arguments: --work",
                      self.usage_error("--work", README_WORKSPACE))

    def test_help_has_one_default_format(self):
        # Words joined by single spaces: argparse wraps the help to the terminal's width.
        text = " ".join(self.exit_output(["--help"], 0).split())
        self.assertIn("--connect-timeout S seconds to wait for the server (default: 10)", text)
        self.assertNotRegex(text, r"default [^:]")


if __name__ == "__main__":
    unittest.main()
