"""A source on a port that can go away (a USB cable pulled, a socket closed): faults are
data, so losing the port moves `status` to reconnecting and every read() after that tries
to reopen it, every REOPEN_INTERVAL s, until it is back. Subclasses give _connect() (open
the port; raises one of `reopen_errors` when it cannot) and _drop_port() (forget it)."""
from __future__ import annotations

import logging
import os
import re
import time

try:
    import fcntl
except ImportError:              # Windows: the OS opens a COM port for one program only
    fcntl = None                 # type: ignore[assignment]

from devices.source import Source, Status

log = logging.getLogger(__name__)

REOPEN_INTERVAL = 0.5      # s between attempts to reopen a port that went away


def one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def port_error(exc: BaseException) -> str:
    """Why a port failed, in words, without pyserial repeating the port's name."""
    code = getattr(exc, "errno", None)
    if code is None and exc.args and isinstance(exc.args[0], int):   # termios.error
        code = exc.args[0]
    if isinstance(code, int) and code > 0:
        return os.strerror(code)
    return re.sub(r"^could not open port .*?: (\[Errno \d+\] )?", "", one_line(exc), flags=re.IGNORECASE)


def url_problem(url: str) -> str | None:
    """What is wrong with a socket:// or rfc2217:// URL, said plainly: for these pyserial
    reports a missing or out-of-range port with an unrelated KeyError or TypeError (None:
    nothing found here; opening may still fail)."""
    import urllib.parse

    scheme, sep, _ = url.partition("://")
    if not sep or scheme.lower() not in ("socket", "rfc2217"):
        return None
    form = f"expected {scheme}://HOST:PORT"
    try:
        parts = urllib.parse.urlsplit(url)
        port = parts.port
    except ValueError as exc:          # "Port out of range 0-65535", "Invalid IPv6 URL"
        return f"{exc} ({form})"
    if not parts.hostname:
        return f"no host ({form})"
    if port is None:
        return f"no port ({form})"
    if not 0 < port < 65536:
        return f"the port must be a number from 1 to 65535 ({form})"
    return _query_problem(scheme.lower(), parts.query)


# The options pyserial's handlers take after "?", each with the values it accepts (None:
# any value, or none). Its own message for a wrong one is a KeyError of its format string.
_LOG_LEVELS = ("debug", "info", "warning", "error")
_OPTIONS: dict[str, dict[str, tuple[str, ...] | None]] = {
    "socket": {"logging": _LOG_LEVELS},
    "rfc2217": {"logging": _LOG_LEVELS, "ign_set_control": None, "poll_modem": None, "timeout": None},
}


def _query_problem(scheme: str, query: str) -> str | None:
    import urllib.parse

    known = _OPTIONS[scheme]
    for option, values in urllib.parse.parse_qs(query, keep_blank_values=True).items():
        if option not in known:
            return f"unknown option {option!r} after '?' ({scheme}:// takes {', '.join(known)})"
        allowed = known[option]
        if allowed is not None and values[0] not in allowed:
            return f"{option}={values[0]!r}: expected one of {', '.join(allowed)}"
        if option == "timeout" and not _is_seconds(values[0]):
            return f"timeout={values[0]!r}: expected a number of seconds"
    return None


def _is_seconds(text: str) -> bool:
    try:
        return float(text) >= 0
    except ValueError:
        return False


class PortBusy(OSError):
    """Another program holds the port (exclusively, as puppet does)."""


def hold_port(path: str) -> int | None:
    """Take the port for this process alone before anything configures it, as pyserial's
    exclusive=True does (flock), so that a second puppet on the same port is refused at once
    instead of both reading half the bytes and taking each other's for a lost port. The lock
    is on a descriptor of its own (the SDK opens the port itself); release_port() frees it.
    PortBusy names the holder when it can; None where the OS has no such locks."""
    if fcntl is None:
        return None
    try:
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError:
        return None              # absent or not allowed: the real open says so in its words
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        holders = port_holders(path)
        raise PortBusy("port busy, held by " + (", ".join(holders) if holders else "another program")) from None
    except OSError:
        pass                     # a file system without locks: nothing to be exclusive about
    return fd


def release_port(fd: int | None) -> None:
    if fd is not None:
        try:
            os.close(fd)
        except OSError:
            pass


def port_holders(path: str) -> list[str]:
    """'PID 123 (command)' of each process holding a lock on the port (Linux /proc/locks)."""
    try:
        st = os.stat(path)
        with open("/proc/locks") as f:
            rows = f.read().splitlines()
    except OSError:
        return []
    inode = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    pids = []
    for row in rows:
        fields = row.split()
        # "1: FLOCK  ADVISORY  WRITE 22648 00:1b:4 0 EOF" (a blocked waiter has "->" first)
        if len(fields) >= 6 and fields[1] != "->" and fields[5] == inode and fields[4] not in pids:
            pids.append(fields[4])
    return [f"PID {pid}" + _command(pid) for pid in pids]


def _command(pid: str) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            words = f.read().split(b"\0")
    except OSError:
        return ""
    text = " ".join(os.path.basename(w.decode(errors="replace")) if i == 0 else w.decode(errors="replace")
                    for i, w in enumerate(words) if w)
    return f" ({text[:60]}{'…' if len(text) > 60 else ''})" if text else ""


class PortSource(Source):
    reopen_errors: tuple[type[BaseException], ...] = (OSError,)
    port_label = "port"            # how the log names the port

    def __init__(self) -> None:
        super().__init__()
        self.last_error = ""
        self._next_reopen = 0.0

    def _connect(self) -> None:
        raise NotImplementedError

    def _drop_port(self) -> None:
        raise NotImplementedError

    def _lost(self, exc: BaseException) -> None:
        """The port went away: count it and start reopening."""
        self.counters.count("disconnect")
        self.last_error = port_error(exc)
        log.warning("%s: lost the port (%s); reopening every %.1f s", self.port_label,
                    self.last_error, REOPEN_INTERVAL)
        self._drop_port()
        self.status = Status.RECONNECTING
        self._next_reopen = time.monotonic() + REOPEN_INTERVAL

    def _try_reopen(self, deadline: float) -> bool:
        """Wait for the next attempt (never past deadline), then try: True when it is back."""
        now = time.monotonic()
        if now < self._next_reopen:
            time.sleep(max(0.0, min(self._next_reopen, deadline) - now))
            if time.monotonic() < self._next_reopen:
                return False
        try:
            self._connect()
        except self.reopen_errors as exc:
            self.last_error = port_error(exc)
            self._drop_port()
            self._next_reopen = time.monotonic() + REOPEN_INTERVAL
            return False
        self.counters.reconnects += 1
        self.status = Status.CONNECTED
        log.warning("%s: port is back", self.port_label)
        return True
