#!/usr/bin/python3
"""Cross-language test: the Python or Node client grounds a recorded simulated scan against a
live p2a-proxy (oracle MLLM) and p2a-server on loopback and must get the same result as the C++
client `p2a ground` on the same scan and servers. Also checks that the client fails cleanly
(exit 1, the folder named on stderr) on a folder that does not exist, and passes the server's
refusal (INVALID_ARGUMENT, a prompt over 1000 characters) on with its code.

Same result: every field of the GroundingResult but the session's id and timings (grasps, their
poses and scores, each prompt's modes, agreement and grasp ranking, frames used) equal, doubles
to 1e-9 relative (see same()). Exit code 77 (ctest's skip) only when the language's gRPC
runtime is absent: python3-grpcio / python3-protobuf, or node with client/node/node_modules.
Usage: client_parity_test.py --lang python|node --bin BUILD/bin --stubs BUILD/python --work DIR
"""

import argparse
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import time

SOURCE_DIR = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENARIO = "breakfast_table"
PROMPTS = ["the handle of the red mug", "something to stir the coffee with"]
VIEWS = 5
SKIP = 77

# Fields that differ between two sessions of the same input by design.
IGNORED = {"session_id", "timings", "total_s"}


def fail(message):
    print(f"FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def skip(message):
    print(f"SKIP: {message}")
    sys.exit(SKIP)


def f32(x):
    return struct.unpack("f", struct.pack("f", x))[0]


def same(a, b, path="result"):
    """Raises AssertionError naming the first field where a and b differ. The clients send the
    same image bytes and camera, and poses computed in each language (the quaternion may differ
    in its last bits: the C++ client takes it from the nearest rotation by SVD); the server and
    the oracle are deterministic given those (the oracle seeds each answer from the prompt and the
    pose to a micrometre). So doubles must agree to 1e-9 relative (measured: bit for bit, 709
    numbers), the float32 graspnet_array as float32 values (protobuf's C++ JSON printer writes
    them with 9 digits, Python's and Node's with the shortest that round-trips), integers, enums
    and strings exactly. A wrong pose, camera or frame order moves answers by millimetres."""
    if isinstance(a, dict) and isinstance(b, dict):
        keys = (set(a) | set(b)) - IGNORED
        for k in sorted(keys):
            if k not in a or k not in b:
                raise AssertionError(f"{path}.{k}: present in only one result")
            same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            raise AssertionError(f"{path}: {len(a)} entries against {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif (isinstance(a, (int, float)) and isinstance(b, (int, float)) and
          not isinstance(a, bool) and not isinstance(b, bool)):
        if ".graspnet_array[" in path:
            equal = f32(a) == f32(b)
        elif isinstance(a, int) and isinstance(b, int):
            equal = a == b
        else:
            equal = abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))
        if not equal:
            raise AssertionError(f"{path}: {a!r} against {b!r}")
    elif a != b:
        raise AssertionError(f"{path}: {a!r} against {b!r}")


def check_runtime(lang, stubs):
    if lang == "python":
        try:
            import grpc  # noqa: F401
            import google.protobuf  # noqa: F401
        except ImportError as e:
            skip(f"python3-grpcio / python3-protobuf not installed ({e}); scripts/setup installs "
                 "them")
        if not os.path.exists(os.path.join(stubs, "point2act", "v1", "grounding_pb2_grpc.py")):
            fail(f"the Python stubs are not in {stubs}: build the p2a_python_stubs target")
        return [sys.executable, os.path.join(SOURCE_DIR, "client/python/examples/ground_dataset.py"),
                "--stubs", stubs]
    node = shutil.which("node")
    if node is None:
        skip("node is not installed; scripts/setup installs nodejs and npm")
    modules = os.path.join(SOURCE_DIR, "client/node/node_modules")
    for m in ("@grpc/grpc-js", "@grpc/proto-loader"):
        if not os.path.isdir(os.path.join(modules, m)):
            skip(f"{modules}/{m} is missing; scripts/setup runs `npm ci` in client/node")
    return [node, os.path.join(SOURCE_DIR, "client/node/examples/ground.js")]


class Service:
    """A server process whose log tells the port it bound ("on port N")."""

    def __init__(self, name, argv, log_path):
        self.name = name
        self.log_path = log_path
        self.log = open(log_path, "w")
        self.process = subprocess.Popen(argv, stdout=self.log, stderr=subprocess.STDOUT)
        self.port = self._wait_for_port()

    def _wait_for_port(self):
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                fail(f"{self.name} exited with {self.process.returncode}: "
                     f"{open(self.log_path).read()}")
            m = re.search(r"on port (\d+)", open(self.log_path).read())
            if m:
                return int(m.group(1))
            time.sleep(0.05)
        fail(f"{self.name} did not report its port within 60 s")

    def stop(self):
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=40)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.log.close()


def run(argv, what, expect=0, timeout=240):
    done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout)
    if done.returncode != expect:
        fail(f"{what} exited with {done.returncode}, expected {expect}:\n{' '.join(argv)}\n"
             f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}")
    return done


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--lang", choices=["python", "node"], required=True)
    p.add_argument("--bin", required=True, help="the build's bin/ (p2a, p2a-sim, p2a-server, ...)")
    p.add_argument("--stubs", required=True, help="the build's python/ (generated stubs)")
    p.add_argument("--work", required=True, help="scratch folder (emptied)")
    args = p.parse_args()
    client = check_runtime(args.lang, args.stubs)

    shutil.rmtree(args.work, ignore_errors=True)
    os.makedirs(args.work)
    scan = os.path.join(args.work, "scan")
    run([os.path.join(args.bin, "p2a-sim"), "render", "--scenario", SCENARIO, "--out", scan,
         "--views", str(VIEWS)], "p2a-sim render")

    services = []
    try:
        proxy = Service("p2a-proxy", [os.path.join(args.bin, "p2a-proxy"), "--listen",
                                      "127.0.0.1:0", "--backend", "oracle", "--oracle-latency",
                                      "0.05", "--no-cache"],
                        os.path.join(args.work, "proxy.log"))
        services.append(proxy)
        server = Service("p2a-server", [os.path.join(args.bin, "p2a-server"), "--listen",
                                        "127.0.0.1:0", "--pointing-proxy",
                                        f"127.0.0.1:{proxy.port}"],
                         os.path.join(args.work, "server.log"))
        services.append(server)
        address = f"127.0.0.1:{server.port}"
        prompts = [a for prompt in PROMPTS for a in ("--prompt", prompt)]

        cpp_out = os.path.join(args.work, "cpp")
        run([os.path.join(args.bin, "p2a"), "ground", "--server", address, "--dataset", scan,
             "--out", cpp_out, "--no-cloud", "--progress", "off"] + prompts, "p2a ground")
        lang_out = os.path.join(args.work, args.lang)
        done = run(client + ["--server", address, "--dataset", scan, "--out", lang_out] + prompts,
                   f"the {args.lang} client")
        print(done.stdout)

        missing = os.path.join(args.work, "no-such-folder")
        bad = run(client + ["--server", address, "--dataset", missing, "--prompt", "x"],
                  f"the {args.lang} client on a missing folder", expect=1, timeout=60)
        if missing not in bad.stderr:
            fail(f"the {args.lang} client's error does not name the folder: {bad.stderr!r}")
        # The server refuses a prompt over its 1000 characters: the client passes its code and
        # message on.
        refused = run(client + ["--server", address, "--dataset", scan, "--prompt", "x" * 1001],
                      f"the {args.lang} client with a prompt the server refuses", expect=1)
        if "INVALID_ARGUMENT" not in refused.stderr or "prompt" not in refused.stderr:
            fail(f"the {args.lang} client does not pass the server's refusal on: "
                 f"{refused.stderr!r}")
    finally:
        for s in reversed(services):
            s.stop()

    with open(os.path.join(cpp_out, "result.json")) as f:
        expected = json.load(f)
    with open(os.path.join(lang_out, "result.json")) as f:
        got = json.load(f)
    if expected.get("state") != "SESSION_STATE_DONE" or len(expected.get("prompts", [])) != 2:
        fail(f"p2a ground's result is not a finished two-prompt session: {expected}")
    if not expected["grasps"] or not all(p["modes"] for p in expected["prompts"]):
        fail("p2a ground's result has no grasps or a prompt without an answer")
    try:
        same(expected, got)
    except AssertionError as e:
        fail(f"the {args.lang} client's result differs from p2a ground's: {e}")
    answer = expected["prompts"][0]["modes"][0]["p_W"]
    print(f"PASS: the {args.lang} client's result equals p2a ground's: {expected['frames_used']} "
          f"frames, {len(expected['grasps'])} grasps, answer 0 at ({answer['x']:.4f}, "
          f"{answer['y']:.4f}, {answer['z']:.4f}) m")


if __name__ == "__main__":
    main()
