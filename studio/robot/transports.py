"""The twin's side of a byte stream: a TCP server for one host at a time, or a pseudo-terminal."""

from __future__ import annotations

import contextlib
import errno
import os
import socket
import tty
from typing import Protocol


class Port(Protocol):
    """A byte stream to one host: non-blocking reads and writes."""

    def poll(self) -> bool:
        """Accept a host where one may connect; True when a new one did."""
        ...

    def connected(self) -> bool: ...
    def read(self, limit: int) -> bytes: ...
    def write(self, data: bytes) -> int: ...
    def cut(self) -> None: ...
    def close(self) -> None: ...


class TcpPort:
    """A listening TCP socket serving one host at a time; a new host may connect later."""

    def __init__(self, host: str, port: int) -> None:
        self._server = socket.create_server((host, port))
        self._server.setblocking(False)
        self.address = self._server.getsockname()[:2]
        self._client: socket.socket | None = None

    def poll(self) -> bool:
        try:
            client, _ = self._server.accept()
        except BlockingIOError:
            return False
        if self._client is not None:
            # The robot has one serial port: a second host is turned away.
            client.close()
            return False
        client.setblocking(False)
        client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._client = client
        return True

    def connected(self) -> bool:
        return self._client is not None

    def read(self, limit: int) -> bytes:
        if self._client is None or limit <= 0:
            return b""
        try:
            data = self._client.recv(limit)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:
            self.cut()
        return data

    def write(self, data: bytes) -> int:
        if self._client is None:
            return len(data)  # nobody on the line: the bytes go nowhere
        try:
            return self._client.send(data)
        except BlockingIOError:
            return 0
        except OSError:
            self.cut()
            return len(data)

    def cut(self) -> None:
        if self._client is not None:
            with contextlib.suppress(OSError):
                self._client.close()
            self._client = None

    def close(self) -> None:
        self.cut()
        self._server.close()


class PtyPort:
    """The master side of a pseudo-terminal; the host opens the slave's path like a UART."""

    def __init__(self) -> None:
        self._master, self._slave = os.openpty()
        # Raw mode: no echo, no line editing, no CR/LF translation, before any host opens it.
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self._cut = False

    def poll(self) -> bool:
        return False

    def connected(self) -> bool:
        return not self._cut

    def read(self, limit: int) -> bytes:
        if self._cut or limit <= 0:
            return b""
        try:
            return os.read(self._master, limit)
        except BlockingIOError:
            return b""
        except OSError as error:
            if error.errno == errno.EIO:  # no slave open: nothing to read
                return b""
            raise

    def write(self, data: bytes) -> int:
        if self._cut:
            return len(data)
        try:
            return os.write(self._master, data)
        except BlockingIOError:
            return 0

    def cut(self) -> None:
        # A cut wire: the twin neither hears nor speaks again on this port.
        self._cut = True

    def close(self) -> None:
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
