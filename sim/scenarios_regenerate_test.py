#!/usr/bin/env python3
"""Checks that sim/scenarios/make_scenarios.py writes exactly the committed scenario files.

The JSON files in sim/scenarios/ are embedded into the simulator and feed every benchmark, and
make_scenarios.py is how they are authored. This test runs the script into a temporary folder
and compares the two sets byte for byte: the same file names, the same bytes. A difference is
reported with the name of the first file that differs and its first differing line; the
committed files are never rewritten here (regenerate them by hand, and expect benchmark numbers
to move, when the script is meant to change them).

Usage: scenarios_regenerate_test.py [SCENARIOS_DIR]   (default: sim/scenarios beside this file)
Exit code 0 when they agree, 1 when they do not.
"""
import difflib
import os
import subprocess
import sys
import tempfile


def first_difference(committed, generated):
    """The first differing line of two byte strings, as a short unified diff."""
    a = committed.decode("utf-8", "replace").splitlines(keepends=True)
    b = generated.decode("utf-8", "replace").splitlines(keepends=True)
    diff = list(difflib.unified_diff(a, b, "committed", "generated", n=1))
    return "".join(diff[:12]) if diff else "(same lines; the bytes differ, e.g. a line ending)\n"


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    scenarios = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else
                                os.path.join(here, "scenarios"))
    script = os.path.join(scenarios, "make_scenarios.py")
    with tempfile.TemporaryDirectory(prefix="p2a-scenarios-") as out:
        run = subprocess.run([sys.executable, script, "--out", out], capture_output=True,
                             text=True)
        if run.returncode != 0:
            print(f"FAIL: {script} --out {out} exited with {run.returncode}:\n{run.stderr}")
            return 1
        committed = sorted(f for f in os.listdir(scenarios) if f.endswith(".json"))
        generated = sorted(f for f in os.listdir(out) if f.endswith(".json"))
        for name in sorted(set(committed) | set(generated)):
            if name not in generated:
                print(f"FAIL: {name}: committed in {scenarios}, but make_scenarios.py does not "
                      "write it")
                return 1
            if name not in committed:
                print(f"FAIL: {name}: make_scenarios.py writes it, but it is not committed in "
                      f"{scenarios}")
                return 1
            with open(os.path.join(scenarios, name), "rb") as f:
                a = f.read()
            with open(os.path.join(out, name), "rb") as f:
                b = f.read()
            if a != b:
                print(f"FAIL: {name}: make_scenarios.py writes other bytes than the committed "
                      f"file ({len(b)} against {len(a)} bytes); first difference:\n"
                      f"{first_difference(a, b)}")
                return 1
        print(f"ok: make_scenarios.py writes the {len(committed)} committed scenario files "
              "byte for byte")
        return 0


if __name__ == "__main__":
    sys.exit(main())
