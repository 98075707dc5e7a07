"""ROS 2 message definitions for embedding in a bag, and message classes by type name.

rosbag2 stores, per schema, the *complete* message definition in ``ros2msg`` encoding: the
top-level ``.msg`` text, then each type it depends on (recursively), each preceded by a line of
80 ``=`` and ``MSG: pkg/Type`` (rosbag2 ``docs/message_definition_encoding.md``). Foxglove,
``mcap_ros2`` and ``rosbags`` build their decoders from that text. The ``.msg`` and ``.json``
(type description with the RIHS01 hash) files come from the installed interface packages'
``share/<pkg>/msg/`` directories, found through ``AMENT_PREFIX_PATH`` and the Python prefix
(the PyPI wheels install them under ``sys.prefix/share``).
"""
from __future__ import annotations

import functools
import importlib
import json
import os
import sys
from pathlib import Path

from hfd_control.bag.errors import MessageDefinitionError

#: Field types of the .msg language that are not messages.
PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})

_SEPARATOR = '=' * 80


def split_type(msgtype: str) -> tuple[str, str]:
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into ``(pkg, Type)``."""
    parts = msgtype.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise MessageDefinitionError(
        f'message type must be pkg/msg/Type or pkg/Type, got {msgtype!r}')


def full_type(msgtype: str) -> str:
    """Normalise a type name to ``pkg/msg/Type``."""
    pkg, name = split_type(msgtype)
    return f'{pkg}/msg/{name}'


def _share_prefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    return prefixes


def _interface_file(pkg: str, name: str, suffix: str) -> Path:
    for prefix in _share_prefixes():
        candidate = prefix / 'share' / pkg / 'msg' / f'{name}{suffix}'
        if candidate.is_file():
            return candidate
    searched = ', '.join(str(p / 'share') for p in _share_prefixes())
    raise MessageDefinitionError(f'{pkg}/msg/{name}{suffix} not found under {searched}')


def _dependencies(pkg: str, text: str) -> list[str]:
    """Message types used by the fields of one ``.msg`` text, as ``pkg/Type``, in order."""
    deps: list[str] = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        field_type = line.split()[0]
        base = field_type.split('[', 1)[0].split('<=', 1)[0]
        if base in PRIMITIVES:
            continue
        dep = base if '/' in base else f'{pkg}/{base}'
        if base == 'Header':  # legacy shorthand of ROS 1, still accepted by rosidl
            dep = 'std_msgs/Header'
        dep_pkg, dep_name = split_type(dep)
        dep = f'{dep_pkg}/{dep_name}'
        if dep not in deps:
            deps.append(dep)
    return deps


@functools.lru_cache(maxsize=None)
def message_definition(msgtype: str) -> str:
    """Complete ``ros2msg`` definition of ``msgtype`` (e.g. ``sensor_msgs/msg/JointState``).

    Raises:
        MessageDefinitionError: the type or one of its dependencies has no ``.msg`` file.
    """
    pkg, name = split_type(msgtype)
    top = _interface_file(pkg, name, '.msg').read_text()
    parts = [top.rstrip('\n')]
    seen = {f'{pkg}/{name}'}
    queue = _dependencies(pkg, top)
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_pkg, dep_name = split_type(dep)
        text = _interface_file(dep_pkg, dep_name, '.msg').read_text()
        parts.append(f'{_SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}')
        queue.extend(d for d in _dependencies(dep_pkg, text) if d not in seen)
    return '\n'.join(parts) + '\n'


@functools.lru_cache(maxsize=None)
def type_hash(msgtype: str) -> str:
    """RIHS01 type hash of ``msgtype`` from its installed type description (``.json``)."""
    pkg, name = split_type(msgtype)
    description = json.loads(_interface_file(pkg, name, '.json').read_text())
    wanted = full_type(msgtype)
    for entry in description.get('type_hashes', []):
        if entry.get('type_name') == wanted:
            return str(entry['hash_string'])
    raise MessageDefinitionError(f'no type hash for {wanted} in its type description')


def message_class(msgtype: str) -> type:
    """Import the rosidl Python class of ``msgtype`` (``sensor_msgs/msg/JointState``)."""
    pkg, name = split_type(msgtype)
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError) as exc:
        raise MessageDefinitionError(f'cannot import message class {full_type(msgtype)}: {exc}')
