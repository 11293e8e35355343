"""A Dask scheduler's address as `--scheduler` takes it, checked before any
client or worker is made: `[tcp|tls|ws|wss://]HOST:PORT`, HOST a name, an
IPv4 address or a bracketed IPv6 one, PORT 1..65535; and how long a client
or a worker tries to reach it."""

import ipaddress
import re

from ..errors import StickleError

CONNECT_TIMEOUT = 30  # s to reach the scheduler, for a client or a worker
_NAME = r"[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
ADDRESS = re.compile(
    rf"(?:(?:tcp|tls|ws|wss)://)?(?P<host>{_NAME}(?:\.{_NAME})*|\[[0-9A-Fa-f:.]+\])"
    r":(?P<port>[0-9]{1,5})"
)


def check_address(address: str, option: str = "--scheduler") -> str:
    """`address` if it is a scheduler's address (see the module), else one
    StickleError naming `option`."""
    if not address.strip():
        raise StickleError(
            f"{option} is empty: give the scheduler's address, tcp://HOST:PORT "
            "(an unset variable?)"
        )
    m = ADDRESS.fullmatch(address)
    host = m["host"] if m else ""
    if host.startswith("["):
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            m = None
    if m is None:
        raise StickleError(
            f"{option} {address!r} is not a scheduler's address: give "
            "tcp://HOST:PORT (or tls://, ws://, wss://), such as "
            "tcp://10.0.0.5:8786"
        )
    if not 1 <= int(m["port"]) <= 65535:
        raise StickleError(
            f"{option} {address!r}: the port must be in 1 .. 65535, got {m['port']}"
        )
    return address
