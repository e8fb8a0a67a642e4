#!/usr/bin/env python3
"""scripts/check-layering must fail on a tree with planted bad includes, naming each file and
line, and must pass over the includes the layer rule allows.

  planted_include_test.py CHECK_LAYERING
"""
import os
import subprocess
import sys
import tempfile

PLANTED = {
    # Must be reported.
    "server/service/bad.cc": '#include "sim/oracle.h"\n',
    "robot_agent/hardware.cc": '#include <vector>\n\n#include "robot_agent/camera/sim_camera.h"\n',
    "client/cli/report.cc": '  #  include "bench/task_outcome.h"\n',
    # Allowed: tests, test support, the simulated backends, sim/ itself, build folders.
    "server/service/bad_test.cc": '#include "sim/oracle.h"\n',
    "server/testing/stack.h": '#include "sim/world.h"\n',
    "robot_agent/sim_backends.cc": '#include "sim/scenario.h"\n',
    "sim/world.cc": '#include "bench/sim_scan.h"\n',
    "build/generated.cc": '#include "sim/oracle.h"\n',
}
EXPECTED = [
    'server/service/bad.cc:1: #include "sim/oracle.h"',
    'robot_agent/hardware.cc:3: #include "robot_agent/camera/sim_camera.h"',
    'client/cli/report.cc:1: #include "bench/task_outcome.h"',
]


def main():
    check = sys.argv[1]
    with tempfile.TemporaryDirectory() as root:
        for path, text in PLANTED.items():
            os.makedirs(os.path.dirname(os.path.join(root, path)), exist_ok=True)
            with open(os.path.join(root, path), "w") as f:
                f.write(text)
        run = subprocess.run([sys.executable, check, "--root", root], capture_output=True,
                             text=True)
    print(run.stdout, end="")
    errors = []
    if run.returncode != 1:
        errors.append(f"exit code {run.returncode}, expected 1")
    reported = [line.strip() for line in run.stdout.splitlines() if line.startswith("  ")]
    if reported != sorted(EXPECTED):
        errors.append(f"reported {reported}, expected {sorted(EXPECTED)}")
    for error in errors:
        print("FAIL: " + error)
    if not errors:
        print("planted includes: each reported with its file and line, the allowed ones not")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
