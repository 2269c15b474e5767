"""A small headless-Chromium driver for the browser tests (DevTools protocol, no extra deps).

Starts ``/usr/bin/chromium`` (or ``$CHROMIUM``) headless with a fresh profile, no
sandbox, background networking and component updates off, software WebGL
(SwiftShader), and ``--remote-debugging-port=0``; reads the chosen port from the
profile's ``DevToolsActivePort`` file and talks to one page over the DevTools
websocket with Tornado's websocket client (Tornado ships with meshcat). Console
errors, uncaught exceptions and failed loads are collected in :attr:`Browser.errors`.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

CANDIDATES = ("chromium", "chromium-browser", "google-chrome")

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-default-apps",
    "--disable-domain-reliability",
    "--disable-client-side-phishing-detection",
    "--disable-features=OptimizationHints,MediaRouter,Translate,AutofillServerCommunication",
    "--no-pings",
    # Resolve no host name at all except the loopback: the tests never leave 127.0.0.1.
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE localhost, EXCLUDE 127.0.0.1",
    "--metrics-recording-only",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--mute-audio",
    "--hide-scrollbars",
    "--remote-debugging-address=127.0.0.1",
    "--remote-debugging-port=0",
)


def find_chromium() -> str | None:
    """Path of a Chromium executable (``$CHROMIUM`` first), or None."""
    explicit = os.environ.get("CHROMIUM")
    if explicit:
        return explicit if Path(explicit).is_file() else None
    if Path("/usr/bin/chromium").is_file():
        return "/usr/bin/chromium"
    for name in CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


class BrowserError(RuntimeError):
    """Chromium did not start, or a DevTools call failed."""


class Browser:
    """One headless Chromium with one page, driven over the DevTools protocol.

    Use as a context manager; the process and its profile directory are removed
    on exit.
    """

    def __init__(self, executable: str, *, width: int = 800, height: int = 600) -> None:
        self.executable = executable
        self.width, self.height = width, height
        self.errors: list[str] = []
        self.console: list[str] = []
        self._profile = tempfile.mkdtemp(prefix="pa-osc-chromium-")
        self._loop = asyncio.new_event_loop()
        self._ws: Any = None
        self._next_id = 0
        self._session: str | None = None
        self._events: list[dict[str, Any]] = []
        self._proc = subprocess.Popen(
            [
                executable,
                *FLAGS,
                f"--user-data-dir={self._profile}",
                f"--window-size={width},{height}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        try:
            self._connect()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ plumbing
    def _connect(self, timeout: float = 30.0) -> None:
        port_file = Path(self._profile) / "DevToolsActivePort"
        deadline = time.monotonic() + timeout
        while not port_file.is_file() or len(port_file.read_text().split()) < 2:
            if self._proc.poll() is not None:
                stderr = (
                    self._proc.stderr.read().decode(errors="replace") if self._proc.stderr else ""
                )
                raise BrowserError(
                    f"chromium exited with {self._proc.returncode}: {stderr[-2000:]}"
                )
            if time.monotonic() > deadline:
                raise BrowserError("chromium did not report its DevTools port in time")
            time.sleep(0.05)  # polling a file another process writes; bounded by deadline
        port, path = port_file.read_text().split()[:2]
        from tornado.websocket import websocket_connect

        url = f"ws://127.0.0.1:{port}{path}"

        async def connect() -> Any:
            return await websocket_connect(url, max_message_size=256 * 1024 * 1024)

        self._ws = self._run(connect())
        target = self.call("Target.createTarget", {"url": "about:blank"}, session=False)
        attached = self.call(
            "Target.attachToTarget",
            {"targetId": target["targetId"], "flatten": True},
            session=False,
        )
        self._session = attached["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.call(f"{domain}.enable")
        self.call(
            "Emulation.setDeviceMetricsOverride",
            {"width": self.width, "height": self.height, "deviceScaleFactor": 1, "mobile": False},
        )

    def _run(self, awaitable: Any, timeout: float = 60.0) -> Any:
        return self._loop.run_until_complete(asyncio.wait_for(awaitable, timeout))

    def _record(self, event: dict[str, Any]) -> None:
        method, params = event.get("method", ""), event.get("params", {})
        if method == "Runtime.exceptionThrown":
            details = params.get("exceptionDetails", {})
            text = details.get("exception", {}).get("description") or details.get("text", "")
            self.errors.append(f"exception: {text}")
        elif method == "Runtime.consoleAPICalled":
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in params["args"])
            self.console.append(f"{params.get('type')}: {text}")
            if params.get("type") in ("error", "assert"):
                self.errors.append(f"console.error: {text}")
        elif method == "Log.entryAdded":
            entry = params.get("entry", {})
            if entry.get("level") == "error":
                self.errors.append(f"log: {entry.get('text')} ({entry.get('url', '')})")
        elif method == "Network.loadingFailed" and not params.get("canceled"):
            self.errors.append(f"load failed: {params.get('errorText')}")
        self._events.append(event)

    async def _call(self, method: str, params: dict[str, Any], session: bool) -> Any:
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params}
        if session and self._session is not None:
            message["sessionId"] = self._session
        await self._ws.write_message(json.dumps(message))
        while True:
            raw = await self._ws.read_message()
            if raw is None:
                raise BrowserError(f"DevTools connection closed during {method}")
            reply = json.loads(raw)
            if reply.get("id") == message["id"]:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            if "method" in reply:
                self._record(reply)

    async def _pump(self, seconds: float) -> None:
        deadline = self._loop.time() + seconds
        while (left := deadline - self._loop.time()) > 0:
            try:
                raw = await asyncio.wait_for(self._ws.read_message(), left)
            except asyncio.TimeoutError:
                return
            if raw is None:
                return
            reply = json.loads(raw)
            if "method" in reply:
                self._record(reply)

    # -------------------------------------------------------------------- public
    def call(
        self, method: str, params: dict[str, Any] | None = None, *, session: bool = True
    ) -> Any:
        """Send one DevTools command and return its result."""
        return self._run(self._call(method, params or {}, session))

    def navigate(self, url: str, timeout: float = 30.0) -> None:
        """Load ``url`` and wait for its load event."""
        self._events.clear()
        self.call("Page.navigate", {"url": url})
        deadline = time.monotonic() + timeout
        while not any(e.get("method") == "Page.loadEventFired" for e in self._events):
            if time.monotonic() > deadline:
                raise BrowserError(f"{url} did not finish loading in {timeout} s")
            self._run(self._pump(0.2))

    def evaluate(self, expression: str) -> Any:
        """Evaluate a JavaScript expression in the page and return its value."""
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True})
        if "exceptionDetails" in result:
            raise BrowserError(f"{expression}: {result['exceptionDetails']}")
        return result.get("result", {}).get("value")

    def screenshot(self, path: str | os.PathLike[str] | None = None) -> bytes:
        """A PNG of the viewport (written to ``path`` too when given)."""
        data = base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"})["data"])
        if path is not None:
            Path(path).write_bytes(data)
        return data

    def poll(self, predicate: Callable[[], bool], timeout: float = 20.0) -> bool:
        """Re-check ``predicate`` while pumping page events, until true or ``timeout`` [s]."""
        deadline = time.monotonic() + timeout
        while True:
            if predicate():
                return True
            if time.monotonic() > deadline:
                return False
            self._run(self._pump(0.1))

    def close(self) -> None:
        """Stop Chromium and remove its profile."""
        with contextlib.suppress(Exception):
            if self._ws is not None:
                self._ws.close()
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(10)
        if self._proc.stderr is not None:
            self._proc.stderr.close()
        self._loop.close()
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@contextlib.contextmanager
def chromium(width: int = 800, height: int = 600) -> Iterator[Browser]:
    """A :class:`Browser` on the Chromium found by :func:`find_chromium`."""
    executable = find_chromium()
    if executable is None:
        raise BrowserError("no Chromium found (apt-get install chromium)")
    with Browser(executable, width=width, height=height) as browser:
        yield browser
