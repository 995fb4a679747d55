"""The local web server: Starlette routes and a WebSocket per page, served by uvicorn on 127.0.0.1.

``GET /`` is the page (``static/index.html`` with its script and style, all in the package: it works
offline), ``GET /scene`` the :class:`~flocking.viewer.Scene` as JSON, ``GET /status`` the latest status,
and ``/ws`` the stream: after every change of the source the page receives the status as JSON text and,
when there is a new one, the binary frame (:mod:`flocking.viewer.frames`); the page sends commands as
JSON (``{"cmd": "pause"}``). Each page has its own sender that always sends the *latest* snapshot, so a
slow page skips frames instead of queueing them, and a closed one is forgotten: the source never waits
for a page. A page that says ``{"cmd": "hello", "value": {"acks": true}}`` acknowledges each frame
(``{"cmd": "ack"}``) and is sent at most two frames ahead of its acknowledgements, so frames never pile up
in the socket buffers of a page slower than the simulation (the frame it draws stays recent).

Starlette and uvicorn come with the optional ``viewer`` extra; without them :class:`Viewer` raises
:class:`~flocking.viewer.MissingExtraError` naming it.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
import threading
from pathlib import Path
from typing import Any

from .._checks import count
from ..errors import InvalidParameterError, InvalidTypeError
from .errors import MissingExtraError, PortError, ViewerError
from .source import _Source

__all__ = ["STATIC", "Viewer", "bind"]

#: The page's files.
STATIC = Path(__file__).resolve().parent / "static"


def _require() -> tuple[Any, Any]:
    try:
        import starlette
        import uvicorn
    except ImportError as err:
        raise MissingExtraError(
            f"the live viewer needs the optional `viewer` extra, but {err.name!r} is not installed: "
            "pip install 'pavnav[viewer]'."
        ) from err
    return starlette, uvicorn


def bind(host: str = "127.0.0.1", port: int = 0, *, fallback: bool = True) -> tuple[socket.socket, str]:
    """A listening socket on ``host:port`` (0: a free port), and a note when `port` was taken.

    Parameters
    ----------
    host : str
    port : int
        0 to 65535.
    fallback : bool, keyword-only
        When `port` is in use, listen on a free port instead (the note says so); otherwise raise.

    Returns
    -------
    (socket.socket, str)
        The socket and the note ("" when the port asked for was free).

    Raises
    ------
    PortError
        If `port` is in use and `fallback` is false, or `host` cannot be bound.
    InvalidParameterError
        If `port` is out of range.
    """
    port = count("port", port)
    if port > 65535:
        raise InvalidParameterError(f"`port` must be in [0, 65535], but found {port!r}.")
    note = ""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        if not port or not fallback:
            raise PortError(f"`port` {port} on {host} cannot be used: {err.strerror or err}.") from err
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            sock.bind((host, 0))
        except OSError as err2:
            sock.close()
            raise PortError(f"`host` {host!r} cannot be bound: {err2.strerror or err2}.") from err2
        note = f"port {port} is in use ({err.strerror or err}); using port {sock.getsockname()[1]} instead"
    sock.listen(64)
    sock.setblocking(False)
    return sock, note


def _app(viewer: Viewer) -> Any:
    from starlette.applications import Starlette
    from starlette.responses import FileResponse, JSONResponse, Response
    from starlette.routing import Route, WebSocketRoute
    from starlette.websockets import WebSocket, WebSocketDisconnect

    source = viewer.source
    files = {"/": ("index.html", "text/html"), "/viewer.js": ("viewer.js", "text/javascript"),
             "/viewer.css": ("viewer.css", "text/css")}  # fmt: skip

    async def page(request: Any) -> Response:
        name, media = files[request.url.path]
        return FileResponse(STATIC / name, media_type=media, headers={"Cache-Control": "no-store"})

    async def scene(request: Any) -> Response:
        return JSONResponse({"kind": source.kind, **source.scene.to_json()})

    async def status(request: Any) -> Response:
        return Response(source.snapshot().status_json(), media_type="application/json")

    async def stream(websocket: WebSocket) -> None:
        await websocket.accept()
        loop = asyncio.get_running_loop()
        changed = asyncio.Event()

        def wake() -> None:
            loop.call_soon_threadsafe(changed.set)

        flow = {"acks": False, "sent": 0, "acked": 0}  # a page that acknowledges frames: <= 2 in flight

        async def send() -> None:
            version, seq = -1, -1
            while True:
                changed.clear()
                snap = source.snapshot()
                if snap.version != version:
                    await websocket.send_text(snap.status_json())
                    version = snap.version
                if snap.seq != seq and (not flow["acks"] or flow["sent"] - flow["acked"] < 2):
                    await websocket.send_bytes(snap.frame)
                    seq = snap.seq
                    flow["sent"] += 1
                    viewer._sent += 1
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(changed.wait(), 1.0)

        async def receive() -> None:
            while True:
                text = await websocket.receive_text()
                try:
                    message = json.loads(text)
                    if isinstance(message, dict) and message.get("cmd") == "ack":
                        flow["acked"] += 1
                        changed.set()
                    elif isinstance(message, dict) and message.get("cmd") == "hello":
                        flow["acks"] = bool((message.get("value") or {}).get("acks"))
                    else:
                        source.command(message)
                except (ValueError, TypeError, AttributeError) as err:  # InvalidParameterError, bad JSON
                    await websocket.send_text(json.dumps({"type": "error", "message": str(err)}))

        source.subscribe(wake)
        viewer._clients += 1
        tasks = [asyncio.create_task(send()), asyncio.create_task(receive())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in tasks:
                task.cancel()
            for task in tasks:
                with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, RuntimeError, OSError):
                    await task
            source.unsubscribe(wake)
            viewer._clients -= 1
            with contextlib.suppress(RuntimeError, OSError, WebSocketDisconnect):
                await websocket.close()

    async def favicon(request: Any) -> Response:
        return Response(status_code=204)

    routes = [Route(path, page) for path in files] + [Route("/favicon.ico", favicon)]
    routes += [Route("/scene", scene), Route("/status", status), WebSocketRoute("/ws", stream)]
    return Starlette(routes=routes)


class Viewer:
    """The server of one source (a :class:`~flocking.viewer.LiveRun` or :class:`~flocking.viewer.Replay`),
    running in a background thread.

    Parameters
    ----------
    source : LiveRun or Replay
    host : str, keyword-only
        Default ``127.0.0.1`` (this machine only).
    port : int, keyword-only
        0 (default) picks a free port.
    fallback : bool, keyword-only
        If `port` is in use, pick a free one (:attr:`note` says so) instead of raising.

    Attributes
    ----------
    url : str
        The page's address, once :meth:`start` has returned.
    note : str
        Why the port differs from the one asked for, or "".

    Raises
    ------
    MissingExtraError
        If the ``viewer`` extra (starlette, uvicorn, websockets) is not installed.
    PortError
        If the port cannot be bound.
    """

    def __init__(
        self, source: _Source, /, *, host: str = "127.0.0.1", port: int = 0, fallback: bool = True
    ) -> None:
        if not isinstance(source, _Source):
            raise InvalidTypeError(
                f"`source` must be a flocking.viewer.LiveRun or Replay, but found {type(source).__name__}."
            )
        _, self._uvicorn = _require()
        self.source = source
        self._socket, self.note = bind(host, port, fallback=fallback)
        self.host, self.port = self._socket.getsockname()[:2]
        self.url = f"http://{self.host}:{self.port}/"
        self._clients = 0
        self._sent = 0
        self._server: Any = None
        self._thread: threading.Thread | None = None

    @property
    def clients(self) -> int:
        """Pages connected now."""
        return self._clients

    def start(self, *, timeout: float = 10.0) -> Viewer:
        """Start serving (and the source's thread); returns when the server accepts connections.

        Raises
        ------
        ViewerError
            If the server did not start within `timeout` seconds.
        """
        if self._thread is not None:
            return self
        protocols = getattr(self._uvicorn.config, "WS_PROTOCOLS", {})
        ws = "websockets-sansio" if "websockets-sansio" in protocols else "websockets"
        # no permessage-deflate: float32 frames hardly compress, and compressing 320 kB a frame (10,000
        # PAVs) cut what reached headless Chromium from ~9.7 to ~5.8 states/s at dt 0.1 (RESULTS.md)
        config = self._uvicorn.Config(
            _app(self), log_level="warning", lifespan="off", ws=ws, timeout_graceful_shutdown=2,
            ws_per_message_deflate=False,
        )  # fmt: skip
        self._server = self._uvicorn.Server(config)
        self._thread = threading.Thread(
            target=self._server.run, kwargs={"sockets": [self._socket]}, name="pavnav-viewer", daemon=True
        )
        self._thread.start()
        self.source.start()
        for _ in range(int(timeout / 0.01)):
            if self._server.started or not self._thread.is_alive():
                break
            threading.Event().wait(0.01)
        if not self._server.started:
            raise ViewerError(f"the viewer's server did not start on {self.url} within {timeout} s.")
        return self

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the source and the server, closing the pages' connections."""
        self.source.stop(timeout)
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout)
        with contextlib.suppress(OSError):
            self._socket.close()

    def __enter__(self) -> Viewer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
