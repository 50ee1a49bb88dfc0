"""Start the three gmam nodes as separate processes and stop them cleanly (no ros2 launch here)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import IO

NODES = ("graph_node", "preprocessing_node", "planner_node")


def node_command(node: str, params: str | Path) -> list[str]:
    # The console scripts sit beside the interpreter in the environment (venv bin/ or colcon lib/).
    exe = Path(sys.executable).parent / node
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", f"gmam_planner.ros.{node}"]
    return cmd + ["--ros-args", "--params-file", str(params)]


class Launch:
    """The three nodes of a cell; output lines prefixed with the node name."""

    def __init__(self, params: str | Path, out: IO[str] | None = None, env: dict[str, str] | None = None):
        self.params, self.out = Path(params), out or sys.stdout
        self.env = dict(env or os.environ, PYTHONUNBUFFERED="1")
        self.procs: dict[str, subprocess.Popen] = {}
        self._threads: list[threading.Thread] = []

    def start(self) -> "Launch":
        for node in NODES:
            self._spawn(node)
        return self

    def _spawn(self, node: str) -> subprocess.Popen:
        proc = subprocess.Popen(node_command(node, self.params), env=self.env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
        self.procs[node] = proc
        t = threading.Thread(target=self._pump, args=(node, proc), daemon=True)
        t.start()
        self._threads.append(t)
        return proc

    def restart(self, node: str) -> subprocess.Popen:
        """Start ``node`` again once it has exited (killed, crashed); its output goes on to the
        same place.  RuntimeError while it still runs."""
        if self.procs[node].poll() is None:
            raise RuntimeError(f"{node} is still running")
        return self._spawn(node)

    def _pump(self, node: str, proc: subprocess.Popen) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            self.out.write(f"[{node}] {line}")
            self.out.flush()

    def failed(self) -> dict[str, int]:
        """Nodes that already exited with an error."""
        return {n: p.returncode for n, p in self.procs.items() if p.poll() not in (None, 0)}

    def stop(self, timeout: float = 15.0) -> dict[str, int]:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        for proc in self.procs.values():
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for t in self._threads:
            t.join(timeout=2.0)
        return {n: p.returncode for n, p in self.procs.items()}

    def __enter__(self) -> "Launch":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def wait_forever(launch: Launch) -> int:
    """Block until Ctrl-C or a node dies; then stop all of them."""
    try:
        while True:
            failed = launch.failed()
            if failed:
                print(f"gmam launch: node(s) exited with errors: {failed}; stopping", file=sys.stderr)
                launch.stop()
                return 1
            if all(p.poll() is not None for p in launch.procs.values()):
                return 0
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("gmam launch: stopping nodes", file=sys.stderr)
        codes = launch.stop()
        return 0 if all(c in (0, -2, 130) for c in codes.values()) else 1
