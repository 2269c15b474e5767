"""A live Meshcat viewer server for replays, bound to 127.0.0.1 unless asked otherwise.

Serves Meshcat's own browser viewer (``/static/``) and its websocket (``/``): each
browser that connects receives the replay scene and plays it. Runs Tornado on its
own event loop in a background thread, so it works from scripts, the CLI and
notebooks alike.

Why not ``meshcat-server`` / ``meshcat.Visualizer()``: meshcat 0.3.2's bridge calls
``app.listen(port)`` without an address, so its web server listens on every
interface whatever ``host`` says; here the listening socket is bound to ``host`` and
nothing else.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import webbrowser
from typing import TYPE_CHECKING, Any

from pa_osc.errors import ConfigError
from pa_osc.viz.html_export import page_html, viewer_js_path
from pa_osc.viz.meshcat_scene import ReplayScene, build_replay_scene

if TYPE_CHECKING:
    from types import TracebackType

    from pa_osc.config.robot import Robot
    from pa_osc.simulation.rollout import Rollout

__all__ = ["ReplayServer", "serve_replay"]

_START_TIMEOUT = 10.0  # [s]


class ReplayServer:
    """A running viewer server; ``close()`` it (or use it as a context manager).

    Args:
        scene: the replay to serve.
        host: address to bind, by default the loopback interface only.
        port: TCP port; None or 0 lets the system pick a free one.

    Attributes:
        host: the bound address.
        port: the bound port.
        url: the viewer page, ``http://HOST:PORT/static/``.
    """

    def __init__(self, scene: ReplayScene, *, host: str = "127.0.0.1", port: int | None = None):
        import tornado.netutil

        self._lock = threading.Lock()
        self._scene = scene
        self._messages = scene.messages()
        self._clients: set[Any] = set()
        self._served_clients = 0
        try:
            self._sockets = tornado.netutil.bind_sockets(port or 0, address=host)
        except OSError as exc:
            raise ConfigError(
                f"cannot bind the viewer server to {host}:{port or 0} ({exc.strerror}); "
                "choose another --port or --host"
            ) from exc
        self.host = host
        self.port = int(self._sockets[0].getsockname()[1])
        shown = f"[{host}]" if ":" in host else host
        self.url = f"http://{shown}:{self.port}/static/"
        self._loop: asyncio.AbstractEventLoop | None = None
        self._started = threading.Event()
        self._stopped = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="pa-osc-viewer", daemon=True)
        self._thread.start()
        if not self._started.wait(_START_TIMEOUT) or self._error is not None:
            self.close()
            raise ConfigError(f"the viewer server did not start: {self._error}")

    # ---------------------------------------------------------------- plumbing
    def _make_app(self) -> Any:
        import tornado.web
        import tornado.websocket

        server = self
        page = page_html(
            title=self._scene.title, connect=True, inline_js=False, legend=self._scene.legend
        )

        class Page(tornado.web.RequestHandler):
            def get(self) -> None:
                self.set_header("Content-Type", "text/html; charset=utf-8")
                self.set_header("Cache-Control", "no-store")
                self.write(page)

        class NoIcon(tornado.web.RequestHandler):
            def get(self) -> None:
                self.set_status(204)

        class Socket(tornado.websocket.WebSocketHandler):
            def open(self, *args: str, **kwargs: str) -> None:
                with server._lock:
                    server._clients.add(self)
                    messages = list(server._messages)
                    server._served_clients += 1
                for message in messages:
                    self.write_message(message, binary=True)

            def on_message(self, message: str | bytes) -> None:
                pass  # the viewer only talks back for image captures, which we never ask

            def on_close(self) -> None:
                with server._lock:
                    server._clients.discard(self)

        return tornado.web.Application(
            [
                (r"/", Socket),
                (r"/static/?", Page),
                (
                    r"/static/(main\.min\.js)",
                    tornado.web.StaticFileHandler,
                    {"path": str(viewer_js_path().parent)},
                ),
                (r"/favicon\.ico", NoIcon),
            ]
        )

    def _run(self) -> None:
        import tornado.httpserver

        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        self._loop = loop
        http: Any = None
        try:

            async def start() -> None:
                nonlocal http
                http = tornado.httpserver.HTTPServer(self._make_app())
                http.add_sockets(self._sockets)

            loop.run_until_complete(start())
        except BaseException as exc:  # reported to the constructor
            self._error = exc
            self._started.set()
            loop.close()
            self._stopped.set()
            return
        self._started.set()
        try:
            loop.run_forever()
        finally:
            if http is not None:
                http.stop()
                loop.run_until_complete(http.close_all_connections())
            loop.close()
            self._stopped.set()

    # ------------------------------------------------------------------ public
    @property
    def clients(self) -> int:
        """Number of browser pages connected right now."""
        with self._lock:
            return len(self._clients)

    @property
    def served_clients(self) -> int:
        """Number of browser pages that have received the scene since the start."""
        with self._lock:
            return self._served_clients

    @property
    def running(self) -> bool:
        """True until :meth:`close`."""
        return self._thread.is_alive() and not self._stopped.is_set()

    def show(self, scene: ReplayScene | Rollout, *, fps: float = 30.0, speed: float = 1.0) -> None:
        """Replace the replay: connected pages redraw at once, new pages get the new one."""
        if not isinstance(scene, ReplayScene):
            scene = build_replay_scene(scene, fps=fps, speed=speed)
        messages = scene.messages()
        import umsgpack

        clear = umsgpack.packb({"type": "delete", "path": "/meshcat/pa_osc"})
        with self._lock:
            self._scene, self._messages = scene, messages
            clients = list(self._clients)

        def push() -> None:
            from tornado.websocket import WebSocketClosedError

            for client in clients:
                with contextlib.suppress(WebSocketClosedError):  # a page closed meanwhile
                    for message in (clear, *messages):
                        client.write_message(message, binary=True)

        if self._loop is not None and self.running:
            self._loop.call_soon_threadsafe(push)

    def open_browser(self) -> None:
        """Open the viewer page in the user's default browser."""
        webbrowser.open(self.url, new=2)

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the server stops or ``timeout`` [s] passes; True if it stopped."""
        return self._stopped.wait(timeout)

    def close(self) -> None:
        """Stop the server and release its port (idempotent)."""
        loop = self._loop
        if loop is not None and not self._stopped.is_set():
            with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
                loop.call_soon_threadsafe(loop.stop)
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(_START_TIMEOUT)
        for sock in self._sockets:
            sock.close()

    def __enter__(self) -> ReplayServer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.running else "closed"
        return f"ReplayServer(url={self.url!r}, {state})"


def serve_replay(
    rollout: Rollout | ReplayScene,
    *,
    host: str = "127.0.0.1",
    port: int | None = None,
    speed: float = 1.0,
    fps: float = 30.0,
    open_browser: bool = False,
    robot: Robot | None = None,
) -> ReplayServer:
    """Start a Meshcat viewer server that plays ``rollout`` to every browser that connects.

    Args:
        rollout: the run to replay (or a built :class:`ReplayScene`).
        host: address to bind; the loopback interface unless you ask for another.
        port: TCP port; None picks a free one (read it from ``.url``).
        speed: playback speed relative to simulated time.
        fps: keyframes per second of playback, in [1/s].
        open_browser: also open the page in the default browser.
        robot: the arm to draw, instead of the one in the rollout's meta.

    Returns:
        The running :class:`ReplayServer`; close it when done.
    """
    scene = (
        rollout
        if isinstance(rollout, ReplayScene)
        else build_replay_scene(rollout, fps=fps, speed=speed, robot=robot)
    )
    server = ReplayServer(scene, host=host, port=port)
    if open_browser:
        server.open_browser()
    return server
