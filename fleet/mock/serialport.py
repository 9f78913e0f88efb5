"""The rover's end of a serial line: a device given (a USB adapter, one end of a ``socat`` pty
pair) or a pseudo-terminal this process opens, whose other end clients open as a serial port.

The line is raw (no echo, no line editing, 8N1) at the baud rate given. Writes never block: what
does not fit into the line's buffer is dropped, as a UART with nobody reading drops bytes.
A pty's rover keeps its client end open itself, so the line stays up between clients (a client
that closes and opens it again finds the rover still there) and nothing it sends is lost to EIO.
"""

from __future__ import annotations

import errno
import logging
import os
import termios
import tty

log = logging.getLogger(__name__)

PTY = "pty"


class SerialPort:
    """One raw serial line; :meth:`open` returns the path clients open."""

    def __init__(self, device: str, baud: int) -> None:
        self.device = device
        self.baud = int(baud)
        self.path: str | None = None
        self.fd: int | None = None
        self._client_fd: int | None = None
        self.dropped_bytes = 0

    def open(self) -> str:
        if self.device == PTY:
            self.fd, self._client_fd = os.openpty()
            self.path = os.ttyname(self._client_fd)
            _raw(self._client_fd, self.baud)
        else:
            self.fd = os.open(self.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
            self.path = self.device
        _raw(self.fd, self.baud)
        os.set_blocking(self.fd, False)
        return self.path

    def read(self) -> bytes:
        """What has arrived (b"" when nothing has, or when the other end of a pty is closed)."""
        try:
            return os.read(self.fd, 4096)
        except BlockingIOError:
            return b""
        except OSError as exc:
            if exc.errno == errno.EIO:  # the other end of a pty closed: nobody on the line
                return b""
            raise

    def write(self, buf: bytes) -> None:
        try:
            sent = os.write(self.fd, buf)
        except BlockingIOError:
            sent = 0
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            sent = 0
        self.dropped_bytes += len(buf) - sent

    def close(self) -> None:
        for fd in (self.fd, self._client_fd):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.fd = self._client_fd = None


def _raw(fd: int, baud: int) -> None:
    tty.setraw(fd)
    attrs = termios.tcgetattr(fd)
    speed = getattr(termios, f"B{baud}", None)
    if speed is None:
        raise ValueError(f"baud rate {baud} is not supported by this system")
    attrs[4] = attrs[5] = speed  # ispeed, ospeed
    attrs[2] |= termios.CLOCAL | termios.CREAD
    termios.tcsetattr(fd, termios.TCSANOW, attrs)
