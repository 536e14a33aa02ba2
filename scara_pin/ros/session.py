"""One ROS node's life in a command: transport first, then rclpy, our own signal handling, clean shutdown.

rclpy's own SIGINT handler shuts the context down at once, so a node cannot publish its last,
safe command after Ctrl-C. Here rclpy is initialised without signal handlers; SIGINT and SIGTERM
only set :attr:`Session.signal` (and call the ``on_signal`` hook, e.g. ``ControlLoop.stop``), and
the command publishes what it must before :meth:`Session.close` shuts rclpy down.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable

from .dds import bound_addresses, check_loopback, configure_transport, describe_bound, import_rclpy
from .driver import make_executor

__all__ = ["Session"]


class Session:
    """An rclpy context, one node and its executor, with SIGINT/SIGTERM turned into a request to stop.

    Args:
        node_name: the node's name.
        allow_network: leave Fast DDS open (see :func:`~scara_pin.ros.dds.configure_transport`).
        executor: ``"events"`` or ``"single-threaded"``.
        log: where the start-up lines go (stderr by default).
    """

    def __init__(
        self,
        node_name: str,
        *,
        allow_network: bool = False,
        executor: str = "events",
        log: Callable[[str], object] | None = None,
    ) -> None:
        self.transport = configure_transport(allow_network)  # before rclpy creates a participant
        rclpy = import_rclpy()
        from rclpy.signals import SignalHandlerOptions

        self.say = log or (lambda line: print(line, file=sys.stderr, flush=True))
        self.signal: int | None = None
        self.on_signal: Callable[[], object] | None = None
        self._previous: dict[int, object] = {}
        self._install_signals()
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(node_name, context=self.context)
        self.executor = make_executor(executor, self.context)
        self.executor.add_node(self.node)
        self.executor_name = executor

    def _install_signals(self) -> None:
        def stop(signum, frame) -> None:
            if self.signal is None:
                self.signal = signum
            if self.on_signal is not None:
                self.on_signal()

        for number in (signal.SIGINT, signal.SIGTERM):
            self._previous[number] = signal.signal(number, stop)

    def announce(self) -> None:
        """Print the transport and the addresses DDS bound; refuse to go on if the restriction did not take.

        Raises:
            InvalidArgument: the loopback profile was applied and a socket is bound elsewhere.
        """
        addresses = bound_addresses()
        self.say(f"{self.node.get_name()}: {self.transport.description}; executor {self.executor_name}")
        self.say(f"{self.node.get_name()}: bound {describe_bound(addresses)}")
        if self.transport.restricted:
            check_loopback(addresses)

    def spin_for(self, seconds: float) -> None:
        """Handle callbacks for ``seconds`` [s] (or until a signal)."""
        import time

        deadline = time.monotonic() + seconds
        while self.signal is None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return
            self.executor.spin_once(timeout_sec=min(remaining, 0.05))

    def close(self) -> None:
        """Destroy the node, shut rclpy down and give the signals back their handlers."""
        try:
            self.executor.shutdown()
            self.node.destroy_node()
            if self.context.ok():
                self.context.shutdown()
        finally:
            for number, handler in self._previous.items():
                signal.signal(number, handler)  # type: ignore[arg-type]

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
