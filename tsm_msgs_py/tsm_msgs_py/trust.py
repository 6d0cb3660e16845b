"""Who may drive the loop: a per-run key, and a tag in every JointState the graph publishes.

rclpy 7.1's message info carries no publisher GID, so a subscriber cannot tell which
writer sent a message; and DDS Security is not in the PyPI build of Fast DDS. A node
that knows the run's key (``TSM_RUN_KEY``, 64 hex digits, set by tsm-launch for each
run and never written to a file or a bag) therefore signs what it publishes and acts
only on messages signed with that key.

The tag is keyed BLAKE2b-256 (a MAC by design, RFC 7693 §2.9; 2.5x faster here than
HMAC-SHA256) over the topic name and the message bytes with an empty
``header.frame_id``, truncated to 96 bits (an online forgery needs about 2^96 tries),
base64url (16 characters), carried in ``header.frame_id``. A message stays an ordinary
``sensor_msgs/JointState``: any ROS 2 tool reads it. The frame_id block then takes 24
bytes, a multiple of 8 like an empty one's, so every later field keeps its alignment and
signing and checking splice bytes instead of re-encoding.

Without a key (nodes started by hand, a rig driver that does not sign) nothing is
signed or checked.
"""

from __future__ import annotations

import binascii
import hashlib
import hmac
import os
import struct

KEY_ENV = 'TSM_RUN_KEY'
TAG_BYTES = 12                                      # 96 bits
TAG_LEN = 16                                        # its base64 characters
_EMPTY_FRAME = struct.pack('<I', 1) + b'\x00' * 4   # length 1 (the NUL), NUL, 3 bytes pad
_TAG_FRAME = struct.pack('<I', TAG_LEN + 1)
_TAG_TAIL = b'\x00' * 4                             # the NUL and 3 bytes pad: 24 bytes in all
_HEAD = 12                                          # encapsulation + stamp
_BODY = _HEAD + len(_EMPTY_FRAME)                    # where an unsigned message's names start
_TAG_END = _HEAD + 4 + TAG_LEN
_SIGNED_BODY = _TAG_END + len(_TAG_TAIL)
assert (_SIGNED_BODY - _BODY) % 8 == 0               # later fields keep their alignment


class RunKeyError(ValueError):
    """A run key that is not 64 hex digits."""


def new_key() -> str:
    """A fresh run key (256 bits, hex)."""
    return os.urandom(32).hex()


def run_env(signed: bool, environ: dict | None = None) -> dict[str, str]:
    """The key variable for the nodes of a run: the one in the environment (a signing rig
    driver shares it), else a new one; none for an unsigned run."""
    if not signed:
        return {}
    return {KEY_ENV: (os.environ if environ is None else environ).get(KEY_ENV) or new_key()}


def load_key(environ: dict | None = None) -> bytes | None:
    """The run key from the environment, or None when the run is unsigned."""
    text = (os.environ if environ is None else environ).get(KEY_ENV, '')
    if not text:
        return None
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b''
    if len(key) != 32:
        raise RunKeyError(f'{KEY_ENV} must be 64 hex digits (a 256-bit key)')
    return key


class Tag:
    """The run key's tags on one topic: a keyed state after the key block and the topic
    name, copied per message, so a tag costs one copy and one compression."""

    def __init__(self, key: bytes, topic: str) -> None:
        self._base = hashlib.blake2b(topic.encode(), key=key, digest_size=TAG_BYTES)

    def text(self, data: bytes) -> bytes:
        """The tag of ``data``: base64url of its MAC."""
        mac = self._base.copy()
        mac.update(data)
        return binascii.b2a_base64(mac.digest(), newline=False).translate(_URLSAFE)

    def sign(self, unsigned: bytes) -> bytes:
        """``unsigned`` (a JointState with an empty frame_id) with its tag in frame_id."""
        mac = self._base.copy()
        mac.update(unsigned)
        tag = binascii.b2a_base64(mac.digest(), newline=False).translate(_URLSAFE)
        return b''.join((unsigned[:_HEAD], _TAG_FRAME, tag, _TAG_TAIL, unsigned[_BODY:]))

    def verify(self, raw: bytes) -> bool:
        """Whether ``raw`` carries a valid tag."""
        if len(raw) < _SIGNED_BODY or raw[_HEAD:_HEAD + 4] != _TAG_FRAME or raw[_TAG_END:_SIGNED_BODY] != _TAG_TAIL:
            return False
        mac = self._base.copy()          # over the unsigned form, fed in pieces
        mac.update(raw[:_HEAD])
        mac.update(_EMPTY_FRAME)
        mac.update(raw[_SIGNED_BODY:])
        tag = binascii.b2a_base64(mac.digest(), newline=False).translate(_URLSAFE)
        return hmac.compare_digest(tag, raw[_HEAD + 4:_TAG_END])


_URLSAFE = bytes.maketrans(b'+/', b'-_')
_TAGS: dict[tuple[bytes, str], Tag] = {}


def tag_for(key: bytes, topic: str) -> Tag:
    """The :class:`Tag` of ``key`` on ``topic``, kept for the next call."""
    tag = _TAGS.get((key, topic))
    if tag is None:
        if len(_TAGS) > 256:           # keys of many runs in one process (tests): start over
            _TAGS.clear()
        tag = _TAGS[key, topic] = Tag(key, topic)
    return tag


def sign(key: bytes, topic: str, unsigned: bytes) -> bytes:
    """``unsigned`` (a JointState with an empty frame_id, as cdr.encode_joint_state makes
    it) with its tag in frame_id."""
    if not unsigned.startswith(_EMPTY_FRAME, _HEAD):
        raise ValueError('only a JointState with an empty frame_id can be signed')
    return tag_for(key, topic).sign(unsigned)


def verify(key: bytes, topic: str, raw: bytes) -> bool:
    """Whether ``raw`` carries a valid tag of ``key`` for ``topic``."""
    return tag_for(key, topic).verify(raw)


def unsigned(raw: bytes) -> bytes:
    """The message as it was before signing (for comparing runs signed with other keys)."""
    if len(raw) >= _SIGNED_BODY and raw[_HEAD:_HEAD + 4] == _TAG_FRAME:
        return raw[:_HEAD] + _EMPTY_FRAME + raw[_SIGNED_BODY:]
    return raw


def tagged_text(key: bytes | None, topic: str, text: str) -> str:
    """``text`` with a tag of ``key`` for ``topic`` appended (``text`` as it is without a key):
    for the few String messages that act on a run (the plant's end-of-run word)."""
    if key is None:
        return text
    return f'{text}:{tag_for(key, topic).text(text.encode()).decode()}'
