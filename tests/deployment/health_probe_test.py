#!/usr/bin/python3
"""p2a-health, the container images' health check, against live services on loopback: the
pointing proxy and a served robot agent answer SERVING (exit 0); a port nobody listens on is
exit 1 with an error that names the address; bad arguments are exit 2.
Usage: health_probe_test.py BUILD/bin"""

import os
import re
import socket
import subprocess
import sys
import time


def fail(message):
    print(f"FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(process, log_path, pattern):
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if process.poll() is not None:
            fail(f"{process.args[0]} exited with {process.returncode}: {open(log_path).read()}")
        m = re.search(pattern, open(log_path).read())
        if m:
            return m
        time.sleep(0.05)
    fail(f"{process.args[0]} did not start: {open(log_path).read()}")


def probe(health, *args, expect):
    done = subprocess.run([health, *args], capture_output=True, text=True, timeout=30)
    if done.returncode != expect:
        fail(f"p2a-health {' '.join(args)}: exit {done.returncode}, expected {expect}: "
             f"{done.stdout}{done.stderr}")
    return done


def main():
    bin_dir = sys.argv[1]
    health = os.path.join(bin_dir, "p2a-health")
    work = os.environ.get("TMPDIR", "/tmp")
    processes = []
    try:
        proxy_log = os.path.join(work, f"p2a-health-test-proxy-{os.getpid()}.log")
        proxy = subprocess.Popen([os.path.join(bin_dir, "p2a-proxy"), "--listen", "127.0.0.1:0",
                                  "--backend", "oracle"], stdout=open(proxy_log, "w"),
                                 stderr=subprocess.STDOUT)
        processes.append(proxy)
        port = wait_for(proxy, proxy_log, r"on port (\d+)").group(1)
        done = probe(health, f"127.0.0.1:{port}", expect=0)
        if "SERVING" not in done.stdout:
            fail(f"p2a-health on the proxy printed {done.stdout!r}")

        agent_port = free_port()
        agent_log = os.path.join(work, f"p2a-health-test-agent-{os.getpid()}.log")
        agent = subprocess.Popen([os.path.join(bin_dir, "p2a-agent"), "--serve",
                                  f"127.0.0.1:{agent_port}", "--server", f"127.0.0.1:{port}",
                                  "--scenario", "breakfast_table"],
                                 stdout=open(agent_log, "w"), stderr=subprocess.STDOUT)
        processes.append(agent)
        wait_for(agent, agent_log, r"serving point2act.v1.Agent")
        probe(health, f"127.0.0.1:{agent_port}", "--timeout", "10", expect=0)

        closed = free_port()
        done = probe(health, f"127.0.0.1:{closed}", "--timeout", "0.5", expect=1)
        if f"127.0.0.1:{closed}" not in done.stderr:
            fail(f"the error does not name the address: {done.stderr!r}")
        done = probe(health, f"127.0.0.1:{port}", "--service", "no.such.Service", expect=1)
        probe(health, f"127.0.0.1:{port}", "--timeout", "-1", expect=1)
        probe(health, expect=2)
    finally:
        for p in processes:
            p.terminate()
            p.wait(timeout=30)
    print("PASS: p2a-health tells serving services from absent ones")


if __name__ == "__main__":
    main()
