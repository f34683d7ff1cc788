"""rospy message classes for withme's neutral messages (:class:`withme.io.rosmsg.Message`).

The types withme carries (``hri_msgs``, ``withme_msgs``: :data:`withme.io.rosmsg.
CARRIED_TYPES`) are generated at run time by genpy from their ``.msg`` text
(:func:`genpy.dynamic.generate_dynamic`, as rosbag does for the types a bag holds), so that
no generated code is kept in the repository; standard types come from Debian's packages.
"""

from __future__ import annotations

import importlib
import threading
from pathlib import Path
from typing import Any

from withme.errors import BackendUnavailable, WithmeError
from withme.io.rosmsg import Message, Time, definition

#: The message packages withme carries that Debian has not (the others are Debian's).
OWN_PACKAGES = ("hri_msgs", "withme_msgs")
_LOCK = threading.Lock()
_CLASSES: dict[str, Any] = {}
_SEPARATOR = "=" * 80


def _standard(msgtype: str) -> Any | None:
    package, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError):
        return None


def message_class(msgtype: str) -> Any:
    """The rospy class of ``package/Name``: Debian's for standard types, else generated from
    the definition withme carries."""
    with _LOCK:
        cls = _CLASSES.get(msgtype)
        if cls is not None:
            return cls
        cls = _standard(msgtype)
        if cls is None:
            cls = _generate(msgtype)
        _CLASSES[msgtype] = cls
        return cls


def _generate(msgtype: str) -> Any:
    import genpy.dynamic

    try:
        text = definition(msgtype)
    except (FileNotFoundError, ValueError):
        raise WithmeError(f"Unknown message type {msgtype!r}.") from None
    parts = [text]
    for dep in _dependencies(text):
        std = _standard(dep)
        if std is None:
            raise BackendUnavailable(f"{msgtype}: depends on {dep}, which is not installed.")
        parts.append(f"{_SEPARATOR}\nMSG: {dep}\n{std._full_text}")
    classes = genpy.dynamic.generate_dynamic(msgtype, "\n".join(parts))
    return classes[msgtype]


def _dependencies(text: str) -> list[str]:
    deps = []
    for line in text.splitlines():
        field = line.split("#", 1)[0].split()
        if len(field) >= 2 and "/" in field[0]:
            deps.append(field[0].split("[", 1)[0])
    return list(dict.fromkeys(deps))


def to_ros(message: Message) -> Any:
    """A rospy message instance of a neutral :class:`~withme.io.rosmsg.Message`."""
    return build(message_class(message.msgtype), message.fields)


def build(cls: Any, fields: dict[str, Any]) -> Any:
    """An instance of the genpy class ``cls`` from neutral ``fields`` (missing = default)."""
    import genpy

    msg = cls()
    for name, slot in zip(cls.__slots__, cls._slot_types, strict=True):
        value = fields.get(name, fields.get(name.lower()))
        if value is None:
            continue
        setattr(msg, name, _value(genpy, slot, value))
    return msg


def _value(genpy: Any, slot: str, value: Any) -> Any:
    if slot in ("time", "duration"):
        ns = value.ns if isinstance(value, Time) else int(value)
        kind = genpy.Time if slot == "time" else genpy.Duration
        return kind(ns // 1_000_000_000, ns % 1_000_000_000)
    if "[" in slot:
        base = slot.split("[", 1)[0]
        if base in ("uint8", "char"):
            return bytes(value)
        return [_value(genpy, base, v) for v in value]
    if "/" in slot or slot == "Header":
        cls = message_class("std_msgs/Header" if slot == "Header" else slot)
        return build(cls, value)
    return value


def install_packages(target: str | Path) -> list[Path]:
    """Write the carried types as genpy-generated Python packages (``hri_msgs.msg``,
    ``withme_msgs.msg``) into ``target`` (a site-packages folder), so that other ROS tools
    in that environment (``rostopic echo /withme/focus``, ``rosbag``) know them. Types that
    Debian already has are left alone. Returns the files written."""
    import genmsg
    import genmsg.msg_loader
    from genpy.generator import msg_generator

    from withme.io.rosmsg import CARRIED_TYPES

    root = Path(target)
    written: list[Path] = []
    packages: dict[str, list[str]] = {}
    for msgtype in CARRIED_TYPES:
        package, name = msgtype.split("/")
        if package not in OWN_PACKAGES:
            continue  # e.g. tf2_msgs: Debian's
        context = genmsg.MsgContext.create_default()
        text = definition(msgtype)
        for dep in _dependencies(text):
            std = _standard(dep)
            if std is None:
                raise BackendUnavailable(f"{msgtype}: depends on {dep}, which is not installed.")
            context.register(dep, genmsg.msg_loader.load_msg_from_string(
                context, std._full_text, dep))
        spec = genmsg.msg_loader.load_msg_from_string(context, text, msgtype)
        context.register(msgtype, spec)
        code = "\n".join(msg_generator(context, spec, {})) + "\n"
        folder = root / package / "msg"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"_{name}.py"
        path.write_text(code, encoding="utf-8")
        written.append(path)
        packages.setdefault(package, []).append(name)
    for package, names in packages.items():
        init = root / package / "__init__.py"
        init.write_text('"""Generated by withme (withme.ros.messages.install_packages)."""\n',
                        encoding="utf-8")
        msg_init = root / package / "msg" / "__init__.py"
        msg_init.write_text("".join(f"from ._{n} import {n}\n" for n in names),
                            encoding="utf-8")
        written += [init, msg_init]
    return written


if __name__ == "__main__":  # python -m withme.ros.messages SITE_PACKAGES
    import sys

    for p in install_packages(sys.argv[1]):
        print(p)
