"""Is ``--scheduler ADDRESS`` a Dask scheduler?  Asked before ``dask.distributed.Client`` is.

``Client`` trusts the other end: it reads the first 8 bytes as the length of a frame, so a
web server's ``HTTP/1.1 400`` becomes a 3 EiB allocation, and a server that keeps the
connection open without answering hangs it forever (its timeout covers the connection,
not the handshake).  A Dask comm over TCP starts with each side sending its handshake
unasked: an 8-byte length, then a small msgpack frame naming the compression and the
pickle protocol.  ``probe_scheduler`` connects, waits at most ``PROBE_SECONDS`` for that
message, and raises ``ConfigError`` ("not a Dask scheduler", exit 2) when it does not come
or does not look like one.  Other schemes (``tls://``, ``ucx://``, ...) cannot be read
without their own handshake and are left to ``Client``, whose errors are reported the same way.
"""

from __future__ import annotations

import logging
import os
import socket
import struct
import time

from vehstab.errors import ConfigError

PROBE_SECONDS = 5.0
DEFAULT_PORT = 8786
MAX_HANDSHAKE_BYTES = 1 << 16
HANDSHAKE_KEYS = (b"compression", b"pickle-protocol")
HINT = "expected the address of a running Dask scheduler, e.g. tcp://host:8786"


def not_a_scheduler(address: str, why: str) -> ConfigError:
    return ConfigError(f"--scheduler {address!r}: not a Dask scheduler ({why}); {HINT}")


def _host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of a TCP address, or None for another scheme."""
    scheme, sep, location = address.partition("://")
    if not sep:
        scheme, location = "tcp", address
    if scheme != "tcp":
        return None
    from distributed.comm.addressing import parse_host_port

    try:
        host, port = parse_host_port(location, default_port=DEFAULT_PORT)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"--scheduler {address!r}: not an address ({exc}); {HINT}") from None
    return host, int(port)


def _read_exactly(sock: socket.socket, n: int, deadline: float, address: str) -> bytes:
    data = b""
    while len(data) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise socket.timeout
        sock.settimeout(left)
        piece = sock.recv(n - len(data))
        if not piece:
            raise not_a_scheduler(address, "it closed the connection without a Dask handshake")
        data += piece
    return data


def probe_scheduler(address: str, seconds: float | None = None) -> None:
    """Raise ConfigError unless a Dask handshake arrives from ``address`` within ``seconds``
    (default ``PROBE_SECONDS``; TCP addresses only; see the module docstring)."""
    where = _host_port(address)
    if where is None:
        return
    seconds = PROBE_SECONDS if seconds is None else seconds
    deadline = time.monotonic() + seconds
    try:
        with socket.create_connection(where, timeout=seconds) as sock:
            (length,) = struct.unpack("Q", _read_exactly(sock, 8, deadline, address))
            if not 0 < length <= MAX_HANDSHAKE_BYTES:
                raise not_a_scheduler(address, f"its first 8 bytes announce {length:,} bytes, not a Dask handshake")
            message = _read_exactly(sock, length, deadline, address)
            if all(key in message for key in HANDSHAKE_KEYS):
                # Answer in kind (its own handshake is a valid one), so that the scheduler
                # sees a comm that opened and closed, not a failed handshake.
                sock.sendall(struct.pack("Q", length) + message)
    except socket.timeout:
        raise not_a_scheduler(address, f"no Dask handshake within {seconds:g} s") from None
    except OSError as exc:
        raise ConfigError(f"--scheduler {address!r}: cannot connect ({exc.strerror or exc}); {HINT}") from None
    if not all(key in message for key in HANDSHAKE_KEYS):
        raise not_a_scheduler(address, "its first message is not a Dask handshake")


def quiet_dask_logs() -> None:
    """Dask's own log lines (a cancelled task's warning when a sweep is interrupted, the
    nanny's at shutdown) are errors only, in this process and in the worker processes it
    starts, unless the user configured them (``DASK_LOGGING__DISTRIBUTED``)."""
    if "DASK_LOGGING__DISTRIBUTED" in os.environ:
        return
    os.environ["DASK_LOGGING__DISTRIBUTED"] = "error"       # inherited by the spawned workers
    logging.getLogger("distributed").setLevel(logging.ERROR)
