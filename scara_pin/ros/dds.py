"""Who can reach the nodes: the DDS transport chosen before rclpy starts, and the addresses it bound.

By default the nodes use :data:`LOOPBACK_PROFILE`, a Fast DDS profile that binds UDP to
127.0.0.1 only (unicast discovery, no multicast) plus shared memory, so nothing outside this host
can publish joint states to the controller or commands to the simulated arm.
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` is not enough: it narrows discovery, yet Fast DDS
still binds its UDP sockets to every interface. The profile is applied through
``FASTDDS_DEFAULT_PROFILES_FILE`` (and the older ``FASTRTPS_DEFAULT_PROFILES_FILE``), which Fast
DDS reads when the first participant is created, hence before :func:`rclpy.init`. Measured on
Kilted: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` even adds a socket on every interface on top of
the profile's, so the restricted transport unsets it (and ``ROS_STATIC_PEERS``).
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from importlib import resources
from typing import NamedTuple

from ..errors import InvalidArgument, MissingDependency

__all__ = ["LOOPBACK_PROFILE", "Transport", "bound_addresses", "configure_transport", "import_rclpy"]

LOOPBACK_PROFILE = str(resources.files(__package__).joinpath("loopback.xml"))
"""The shipped Fast DDS profile: UDP on 127.0.0.1 and shared memory only."""

_PROFILE_VARIABLES = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")
_FAST_DDS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")
_FAST_DDS_2_DISTROS = ("humble", "iron", "jazzy")

INSTALL_LINE = 'pip install "scara_pin[ros]"'


class Transport(NamedTuple):
    """The transport the nodes will use.

    Attributes:
        profile: the Fast DDS profile file applied (None: Fast DDS's defaults).
        restricted: True when it is the loopback profile.
        domain_id: ``ROS_DOMAIN_ID`` (0 when unset).
        description: one line for the user.
    """

    profile: str | None
    restricted: bool
    domain_id: int
    description: str


def configure_transport(allow_network: bool, environ: MutableMapping[str, str] | None = None) -> Transport:
    """Choose the transport by setting the profile variables in ``environ`` (default: this process's).

    Args:
        allow_network: True to leave Fast DDS as the environment has it (its defaults bind every
            interface). A profile of the user's own in ``FASTDDS_DEFAULT_PROFILES_FILE`` (or the
            older name) is also left as it is: choosing one is opening on purpose.
        environ: the environment to change.

    Raises:
        InvalidArgument: ``ROS_DOMAIN_ID`` is not an integer in [0, 232], or another RMW than
            Fast DDS is chosen without ``allow_network`` (the loopback profile is Fast DDS's).
    """
    env = os.environ if environ is None else environ
    domain_text = env.get("ROS_DOMAIN_ID", "").strip() or "0"
    try:
        domain_id = int(domain_text)
    except ValueError:
        domain_id = -1
    if not 0 <= domain_id <= 232:
        raise InvalidArgument(f"ROS_DOMAIN_ID must be an integer in [0, 232], got {env.get('ROS_DOMAIN_ID')!r}")
    rmw = env.get("RMW_IMPLEMENTATION", "")
    own = next((env[name] for name in _PROFILE_VARIABLES if env.get(name) and env[name] != LOOPBACK_PROFILE), None)
    if allow_network or own:
        source = f"your profile {own}" if own else "Fast DDS's defaults: every interface"
        return Transport(own, False, domain_id, f"DDS as configured ({source}, not restricted), domain {domain_id}")
    if rmw not in _FAST_DDS:
        raise InvalidArgument(
            f"RMW_IMPLEMENTATION={rmw}: the loopback restriction is a Fast DDS profile; unset it (Fast DDS), or pass "
            "--allow-network and restrict that middleware yourself"
        )
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = LOOPBACK_PROFILE
    if env.get("ROS_DISTRO", "").lower() in _FAST_DDS_2_DISTROS:  # Fast DDS 2 reads the older name only
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = LOOPBACK_PROFILE
    # Measured: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps adds a UDP socket on every
    # interface over the profile's (0.0.0.0 and the host's address), the opposite of what it says.
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    env.pop("ROS_STATIC_PEERS", None)
    return Transport(
        LOOPBACK_PROFILE,
        True,
        domain_id,
        f"DDS on loopback and shared memory only (--allow-network opens it), domain {domain_id}",
    )


def import_rclpy():
    """rclpy, or :class:`MissingDependency` naming the extra to install."""
    try:
        import rclpy
    except ImportError:
        raise MissingDependency(f"rclpy is not importable; {INSTALL_LINE} (or source a ROS 2 installation)") from None
    return rclpy


def bound_addresses(pid: int | None = None) -> list[tuple[str, str, int]]:
    """The (protocol, address, port) of every IP socket a process has bound, sorted (default: this one).

    Raises:
        MissingDependency: psutil is not installed (it comes with the ``ros`` extra).
    """
    try:
        import psutil
    except ImportError:
        raise MissingDependency(f"psutil is not installed; {INSTALL_LINE}") from None
    import socket

    process = psutil.Process(pid)
    out = set()
    for connection in process.net_connections(kind="inet"):
        if not connection.laddr:
            continue
        protocol = "udp" if connection.type == socket.SOCK_DGRAM else "tcp"
        out.add((protocol, connection.laddr.ip, connection.laddr.port))
    return sorted(out)


def describe_bound(addresses: list[tuple[str, str, int]]) -> str:
    """One line listing bound addresses, grouped by address."""
    by_address: dict[str, list[str]] = {}
    for protocol, ip, port in addresses:
        by_address.setdefault(ip, []).append(f"{protocol}/{port}")
    if not by_address:
        return "no IP sockets bound (shared memory only)"
    return "; ".join(f"{ip}: {' '.join(ports)}" for ip, ports in sorted(by_address.items()))


def check_loopback(addresses: list[tuple[str, str, int]]) -> None:
    """Raise if any bound address is outside 127.0.0.0/8 (a profile that did not take).

    Raises:
        InvalidArgument: names the addresses.
    """
    outside = sorted({ip for _, ip, _ in addresses if not ip.startswith("127.")})
    if outside:
        raise InvalidArgument(
            f"DDS bound {outside} although the loopback profile was applied; refusing to run open to the network"
        )
