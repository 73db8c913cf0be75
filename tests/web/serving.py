"""`npo serve` as a subprocess on a free port, for the browser tests."""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
READY = re.compile(r"the console is at (https?://\S+?)/ ")


@dataclass
class Server:
    """A running `npo serve`; ``output`` collects what it printed."""

    process: subprocess.Popen[str]
    url: str
    db: Path
    output: list[str] = field(default_factory=list)

    def stop(self) -> int:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(5)
        return int(self.process.returncode)


def start_server(db: Path, *args: str, timeout_s: float = 40.0) -> Server:
    command = [sys.executable, "-m", "app.cli.main", "serve", "--port", "0", "--db", str(db), *args]
    process = subprocess.Popen(
        command,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    lines: queue.Queue[str | None] = queue.Queue()
    output: list[str] = []

    def pump() -> None:
        assert process.stdout is not None
        for line in process.stdout:
            output.append(line)
            lines.put(line)
        lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    while True:
        try:
            line = lines.get(timeout=timeout_s)
        except queue.Empty:
            process.kill()
            raise AssertionError(f"npo serve did not start: {''.join(output)}") from None
        if line is None:
            raise AssertionError(f"npo serve exited: {''.join(output)}")
        found = READY.search(line)
        if found:
            return Server(process, found.group(1), db, output)
