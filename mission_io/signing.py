"""MAVLink 2 signing keys from key files.

A key file holds exactly 32 raw bytes, or 64 hex digits, or any other text taken as a
passphrase whose SHA-256 is the key (MAVProxy's ``signing setup <passphrase>``). The mock
rover (fleet.mock) reads the same three forms.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from mission_io.errors import MissionInputError

__all__ = ["load_signing_key", "signing_key_from_bytes"]


def signing_key_from_bytes(raw: bytes, name: str = "signing key") -> bytes:
    if len(raw) == 32:
        return bytes(raw)
    try:
        text = raw.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise MissionInputError(f"{name}: neither 32 raw bytes nor UTF-8 text ({len(raw)} bytes)") from None
    if not text:
        raise MissionInputError(f"{name}: empty key")
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    return hashlib.sha256(text.encode("utf-8")).digest()


def load_signing_key(path: str | Path) -> bytes:
    """The 32-byte key in ``path`` (see the module text for the accepted forms)."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise MissionInputError(f"signing key file {path}: {exc.strerror or exc}") from exc
    return signing_key_from_bytes(raw, name=f"signing key file {path}")
