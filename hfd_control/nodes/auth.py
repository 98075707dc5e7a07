"""Optional message authentication of force commands and resets: HMAC-SHA256, shared key file.

With ``auth_key_file`` set, the saturation node signs every ``/hfd/force_cmd`` and plant_sim /
the CiA 402 driver take only samples whose tag verifies; resets then come only as signed tokens
(``python -m hfd_control.nodes.operator reset --key FILE``). No DDS security is needed, so it
works with the PyPI Fast DDS (which has none).

Where the tag goes: ``header.frame_id`` of the ``JointState`` (otherwise empty in the contract)
holds ``TAG_HEX`` hex digits, the first 128 bits of HMAC-SHA256(key, CDR bytes of the message
with an empty frame_id, from the stamp on) — so the tag covers the stamp, the channel names and
every value. The signed message is an ordinary ``JointState`` (any ROS tool reads it); its
frame_id makes it 32 bytes longer, which keeps the doubles' 8-byte CDR alignment.

Reset token (``std_msgs/String`` on :data:`TOPIC_RESET_AUTH`): ``reset <wall_ns> <tag>`` with the
tag over ``b'hfd-reset:' + wall_ns``; accepted once, if ``wall_ns`` is newer than the last
accepted token and within :data:`RESET_WINDOW_S` of the receiver's wall clock.

Not covered (docs/faults_and_security.md, "Threat model"): replay of a command recorded in an
earlier run with the same key (the stamps repeat from 0 each run: write a fresh key per run),
reading the topics, flooding, and anyone who can read the key file.
"""
import hashlib
import hmac
import os
import stat
import struct
import time
from typing import Optional, Tuple

from hfd_control.contract import TOPIC_RESET_AUTH  # noqa: F401 - the token topic, re-exported
from hfd_control.core.errors import HfdError

TAG_BYTES = 16
TAG_HEX = 2 * TAG_BYTES
MIN_KEY_BYTES = 16
RESET_WINDOW_S = 2.0

_U32 = struct.Struct('<I')
#: frame_id '' in our codecs' layout: length 1, NUL, 3 bytes of padding (bytes 12..20).
_PLAIN_FRAME = _U32.pack(1) + bytes(4)
_SIGNED_LEN = _U32.pack(TAG_HEX + 1)
_SHIFT = TAG_HEX                     # signed frame_id: 4 + 33 + 3 bytes = 8 + 32


class AuthError(HfdError, ValueError):
    """The key file is missing, readable by others, or too short."""


def load_key(path: str) -> bytes:
    """The key in ``path`` (raw bytes, surrounding whitespace stripped).

    Refused: a missing or non-regular file, a file readable or writable by group or others
    (mode must be 0600 or stricter, as ssh requires of its keys), fewer than 16 bytes."""
    try:
        st = os.stat(path)
    except OSError as exc:
        raise AuthError(f'auth_key_file {path!r}: {exc.strerror}') from None
    if not stat.S_ISREG(st.st_mode):
        raise AuthError(f'auth_key_file {path!r} is not a regular file')
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o077:
        raise AuthError(f'auth_key_file {path!r} has mode {mode:04o}; it must not be readable '
                        f'or writable by group or others (chmod 600 {path})')
    with open(path, 'rb') as f:
        key = f.read().strip()
    if len(key) < MIN_KEY_BYTES:
        raise AuthError(f'auth_key_file {path!r} holds {len(key)} bytes; at least '
                        f'{MIN_KEY_BYTES} are needed (e.g. head -c 32 /dev/urandom | base64)')
    return key


def write_key(path: str) -> None:
    """A new random key (32 bytes, base64) in ``path``, mode 0600."""
    import base64
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, 'wb') as f:
        f.write(base64.b64encode(os.urandom(32)) + b'\n')
    os.chmod(path, 0o600)


class Authenticator:
    """Sign and verify serialized ``JointState`` samples and reset tokens with one key."""

    __slots__ = ('_key', 'last_reset_ns')

    def __init__(self, key: bytes) -> None:
        self._key = bytes(key)
        self.last_reset_ns = 0

    def _tag(self, data: bytes) -> bytes:
        return hmac.digest(self._key, data, hashlib.sha256)[:TAG_BYTES].hex().encode()

    def sign(self, plain: bytes) -> bytes:
        """The signed form of a sample serialized with an empty frame_id (our codecs)."""
        if plain[12:20] != _PLAIN_FRAME:
            raise ValueError('sign() needs a JointState serialized with an empty frame_id')
        return plain[:12] + _SIGNED_LEN + self._tag(plain[4:]) + bytes(4) + plain[20:]

    def verify(self, signed: bytes) -> Optional[bytes]:
        """The plain sample (empty frame_id) if the tag verifies, else None."""
        if signed[12:16] != _SIGNED_LEN or len(signed) < 20 + _SHIFT:
            return None
        plain = signed[:12] + _PLAIN_FRAME + signed[20 + _SHIFT:]
        if hmac.compare_digest(signed[16:16 + TAG_HEX], self._tag(plain[4:])):
            return plain
        return None

    # ---- reset tokens ----
    def reset_token(self, wall_ns: Optional[int] = None) -> str:
        """``reset <wall_ns> <tag>`` for now (or ``wall_ns``)."""
        t = time.time_ns() if wall_ns is None else int(wall_ns)
        return f'reset {t} {self._tag(b"hfd-reset:%d" % t).decode()}'

    def check_reset_token(self, text: str, now_ns: Optional[int] = None) -> Tuple[bool, str]:
        """``(accepted, reason)``; an accepted token cannot be used again."""
        parts = text.split()
        if len(parts) != 3 or parts[0] != 'reset' or not parts[1].isdigit():
            return False, 'malformed reset token (want "reset <wall_ns> <tag>")'
        t = int(parts[1])
        if not hmac.compare_digest(parts[2].encode(), self._tag(b'hfd-reset:%d' % t)):
            return False, 'reset token does not verify with the key'
        now = time.time_ns() if now_ns is None else now_ns
        if abs(now - t) > RESET_WINDOW_S * 1e9:
            return False, (f'reset token is {(now - t) / 1e9:+.1f} s off this clock (allowed '
                           f'±{RESET_WINDOW_S} s)')
        if t <= self.last_reset_ns:
            return False, 'reset token already used (replay)'
        self.last_reset_ns = t
        return True, 'authenticated reset'


def authenticator(path: str) -> Optional[Authenticator]:
    """An :class:`Authenticator` for the key in ``path``, or None when ``path`` is empty."""
    return Authenticator(load_key(path)) if path else None
