"""A meshcat server bound to localhost only.

meshcat's own ``meshcat-server`` binds its ZeroMQ socket to 127.0.0.1 but lets tornado's web
server listen on every interface. This runs the same bridge with the web server bound to
127.0.0.1 too: ``python -m scara_pin.viz.server`` prints ``zmq_url=...`` and ``web_url=...``
like meshcat's and serves until stopped. :class:`LocalServer` starts it as a subprocess.
"""

from __future__ import annotations

import atexit
import os
import re
import subprocess
import sys
import time
import typing

from ..errors import MissingDependency, ScaraPinError

__all__ = ["LocalServer", "ServerError"]

HOST = "127.0.0.1"


class ServerError(ScaraPinError, RuntimeError):
    """The meshcat server did not start."""


class LocalServer:
    """A localhost-only meshcat server in a subprocess; stop it with :meth:`close`.

    Attributes:
        zmq_url: where :class:`meshcat.Visualizer` connects.
        web_url: the page to open in a browser (http://127.0.0.1:PORT/static/).
    """

    def __init__(self, timeout: float = 20.0) -> None:
        try:
            import meshcat  # noqa: F401
        except ImportError:
            raise MissingDependency("meshcat is not installed; pip install 'scara_pin[viz]'") from None
        self._process = subprocess.Popen(
            [sys.executable, "-u", "-m", "scara_pin.viz.server"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
            env=dict(os.environ),
        )
        atexit.register(self.close)
        stdout, stderr = (
            typing.cast(typing.IO[bytes], self._process.stdout),
            typing.cast(typing.IO[bytes], self._process.stderr),
        )
        lines: list[str] = []
        deadline = time.monotonic() + timeout
        while len(lines) < 2 and time.monotonic() < deadline:
            line = stdout.readline().decode("utf-8").strip()
            if not line and self._process.poll() is not None:
                error = stderr.read().decode("utf-8").strip().splitlines()
                raise ServerError(f"meshcat server exited: {error[-1] if error else 'no message'}")
            if line.startswith(("zmq_url=", "web_url=")):
                lines.append(line)
        if len(lines) < 2:
            self.close()
            raise ServerError(f"meshcat server did not start within {timeout} s")
        self.zmq_url = lines[0].split("=", 1)[1]
        self.web_url = lines[1].split("=", 1)[1]

    @property
    def pid(self) -> int:
        """Process id of the server subprocess (to inspect its sockets)."""
        return self._process.pid

    @property
    def running(self) -> bool:
        """Whether the server process is alive."""
        return self._process.poll() is None

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._process.poll() is None:
            self._process.kill()
            self._process.wait()
        for stream in (self._process.stdout, self._process.stderr):
            if stream is not None:
                stream.close()

    def __enter__(self) -> LocalServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def main() -> None:
    """Serve meshcat on 127.0.0.1 (ZeroMQ and web) until killed."""
    from meshcat.servers import zmqserver

    class LocalBridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kwargs: listen(port, address=HOST, **kwargs)
            return app

    bridge = LocalBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    if not re.match(rf"\w+://{re.escape(HOST)}:", bridge.zmq_url):
        raise SystemExit(f"refusing to serve on {bridge.zmq_url}")
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
