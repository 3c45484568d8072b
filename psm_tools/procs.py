"""Node subprocesses for tests and the bringup: start, wait until ready, stop cleanly, keep output.

A `NodeProcess` runs one command (usually ``python -m package.module --ros-args ...``) in its own
process group with the caller's environment plus overrides, merges stdout and stderr into one
line buffer (optionally tee'd to a log file) and stops it with SIGINT first (a clean rclpy
shutdown), then SIGTERM, then SIGKILL.  Only the process it started (and that process's group)
is ever signalled.
"""

from __future__ import annotations

import os
import pathlib
import re
import signal
import subprocess
import sys
import threading
import time
from typing import IO, Mapping, Optional, Sequence

from psm_tools.waiting import wait_for

__all__ = ['NodeProcess', 'python_module_cmd', 'stop_all']


def python_module_cmd(module: str, *args: str) -> list[str]:
    """Return the command running ``python -m module args`` with this interpreter."""
    return [sys.executable, '-m', module, *args]


class NodeProcess:
    """One subprocess with collected output and a clean stop.

    Parameters
    ----------
    cmd : sequence of str
        The command line.
    name : str
        Short name used in messages and as the log prefix.
    env : mapping, optional
        Variables added to (or overriding) the current environment.
    log_path : path, optional
        If given, every output line is also appended to this file.
    cwd : path, optional
        Working directory.
    echo : bool
        Also print every output line, prefixed with ``[name]``, to stderr.

    """

    def __init__(self, cmd: Sequence[str], name: str = 'proc',
                 env: Optional[Mapping[str, str]] = None,
                 log_path: Optional[str | pathlib.Path] = None,
                 cwd: Optional[str | pathlib.Path] = None, echo: bool = False) -> None:
        """Start the process (see the class docstring for the parameters)."""
        if not cmd:
            raise ValueError('cmd: expected a non-empty command line')
        self.cmd = [str(c) for c in cmd]
        self.name = name
        self.echo = echo
        full_env = dict(os.environ)
        full_env.setdefault('PYTHONUNBUFFERED', '1')
        if env:
            full_env.update({str(k): str(v) for k, v in env.items()})
        self._lines: list[str] = []
        self._lock = threading.Lock()
        self._log: Optional[IO[str]] = None
        if log_path is not None:
            pathlib.Path(log_path).parent.mkdir(parents=True, exist_ok=True)
            self._log = open(log_path, 'a', encoding='utf-8')
        self.proc = subprocess.Popen(
            self.cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=full_env, cwd=None if cwd is None else str(cwd), text=True, bufsize=1,
            errors='replace', start_new_session=True)
        self.pid = self.proc.pid
        self._reader = threading.Thread(target=self._read, name=f'{name}-output', daemon=True)
        self._reader.start()

    def _read(self) -> None:
        """Collect output lines until the pipe closes."""
        stream = self.proc.stdout
        if stream is None:
            return
        for line in stream:
            line = line.rstrip('\n')
            with self._lock:
                self._lines.append(line)
                if self._log is not None:
                    self._log.write(line + '\n')
                    self._log.flush()
            if self.echo:
                print(f'[{self.name}] {line}', file=sys.stderr, flush=True)

    @property
    def output(self) -> str:
        """Return all output collected so far (stdout and stderr merged)."""
        with self._lock:
            return '\n'.join(self._lines)

    @property
    def lines(self) -> list[str]:
        """Return a copy of the output lines collected so far."""
        with self._lock:
            return list(self._lines)

    @property
    def returncode(self) -> Optional[int]:
        """Return the exit code, or None while running."""
        return self.proc.poll()

    def running(self) -> bool:
        """Return True while the process has not exited."""
        return self.proc.poll() is None

    def wait_for_output(self, pattern: str, timeout: float, period: float = 0.05) -> bool:
        """Wait until an output line matches the regular expression pattern.

        Returns False on timeout or if the process exits without printing it.
        """
        regex = re.compile(pattern)

        def seen() -> bool:
            if any(regex.search(line) for line in self.lines):
                return True
            return False

        def done() -> bool:
            return seen() or not self.running()

        wait_for(done, timeout, period)
        if not seen() and not self.running():
            self._reader.join(timeout=1.0)
        return seen()

    def wait(self, timeout: Optional[float] = None) -> Optional[int]:
        """Wait for the process to exit; return its code, or None on timeout."""
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None
        self._reader.join(timeout=2.0)
        return code

    def _signal(self, sig: int, group: bool) -> None:
        """Send sig to the process (or its own process group); ignore if already gone."""
        try:
            if group:
                os.killpg(self.pid, sig)
            else:
                self.proc.send_signal(sig)
        except ProcessLookupError:
            pass

    def stop(self, timeout: float = 5.0, group: bool = False) -> int:
        """Stop the process: SIGINT, then SIGTERM, then SIGKILL, waiting up to timeout after each.

        Parameters
        ----------
        timeout : float
            Grace period after each signal (s).
        group : bool
            Signal the whole process group the process leads (for commands that fork).

        Returns
        -------
        int
            The exit code (negative: killed by that signal).

        """
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if not self.running():
                break
            self._signal(sig, group)
            if self.wait(timeout) is not None:
                break
        code = self.proc.wait()
        self._reader.join(timeout=2.0)
        self.close_log()
        return code

    def close_log(self) -> None:
        """Close the log file, if any."""
        with self._lock:
            if self._log is not None:
                self._log.close()
                self._log = None

    def __enter__(self) -> 'NodeProcess':
        """Return self."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Stop the process."""
        self.stop()

    def __repr__(self) -> str:
        """Return a short description."""
        return f'NodeProcess({self.name!r}, pid={self.pid}, returncode={self.returncode})'


def stop_all(procs: Sequence[NodeProcess], timeout: float = 5.0) -> dict[str, int]:
    """Stop several processes (SIGINT to all at once, then escalate); return name -> code."""
    for p in procs:
        if p.running():
            p._signal(signal.SIGINT, False)
    deadline = time.monotonic() + timeout
    for p in procs:
        p.wait(max(0.0, deadline - time.monotonic()))
    return {p.name: p.stop(timeout) for p in procs}
