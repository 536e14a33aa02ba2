"""Reading a URDF before any parser sees it: one clear line per problem, never the parser's own.

Pinocchio's URDF reader (urdfdom) prints its complaints on the C-level stderr and then raises a
generic "not a valid URDF"; worse, it silently reads a ``nan`` or overflowing mass as zero. So
:func:`read_urdf` checks the document itself with lxml first and names the joint or link at
fault:

* the file is well-formed XML (any declared encoding: UTF-8, UTF-16, Latin-1 ...) with a
  ``<robot>`` root; entity declarations and XInclude are refused (never expanded);
* there is at least one ``<link>``; link and joint names are unique; every joint names a
  parent and a child link that exist;
* every number the dynamics read (origins, axes, masses, inertias, limits, dynamics) is finite.

What urdfdom reads and ignores is read here too, with a note (:attr:`UrdfDocument.notes`, shown as
a warning): attributes and elements of a namespace prefix the file never declares (``drake:``
in Drake's UR e-series files) are removed before the parser sees the file. Unknown tags are left
as they are (urdfdom skips them).

A revolute, prismatic or continuous joint without ``<limit>``, or whose ``<limit>`` lacks ``effort`` or
``velocity``, is not a parse error here: the missing values are filled with zero (so the parser
accepts the file) and recorded in :attr:`UrdfDocument.missing_limits`, so that
:meth:`scara_pin.Robot.completeness` can name the joint and what is missing.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import lxml.etree as etree

from .errors import InvalidURDF, RobotNotFound

__all__ = ["UrdfDocument", "check_urdf_text", "quiet_stderr", "read_urdf"]

_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
_XINCLUDE = "{http://www.w3.org/2001/XInclude}"
_LIMITED_KINDS = ("revolute", "prismatic", "continuous")
_KNOWN_KINDS = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_MAX_BYTES = 64 * 1024 * 1024

# (element path below <link> or <joint>, attribute, values expected: 1 number or 3)
_NUMBERS = (
    ("origin", "xyz", 3),
    ("origin", "rpy", 3),
    ("axis", "xyz", 3),
    ("inertial/origin", "xyz", 3),
    ("inertial/origin", "rpy", 3),
    ("inertial/mass", "value", 1),
    *(("inertial/inertia", name, 1) for name in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")),
    *(("limit", name, 1) for name in ("lower", "upper", "effort", "velocity")),
    ("dynamics", "damping", 1),
    ("dynamics", "friction", 1),
    ("mimic", "multiplier", 1),
    ("mimic", "offset", 1),
)


class UrdfDocument(NamedTuple):
    """A checked URDF.

    Attributes:
        xml: the document as UTF-8 text, with missing limit values filled in (see module doc).
        missing_limits: per joint, what its ``<limit>`` lacked (``"<limit>"``, ``"effort"``,
            ``"velocity"``).
        notes: what was read leniently, as urdfdom reads it (undeclared namespace prefixes), one
            line each: warnings, not errors.
    """

    xml: str
    missing_limits: dict[str, tuple[str, ...]]
    notes: tuple[str, ...] = ()


def read_urdf(path: Path) -> UrdfDocument:
    """Read and check the URDF at ``path``.

    Raises:
        RobotNotFound: the file cannot be read.
        InvalidURDF: any problem of the module docstring, naming the file and the item.
    """
    try:
        if path.stat().st_size > _MAX_BYTES:
            raise InvalidURDF(f"{path}: {path.stat().st_size} bytes is larger than a URDF can be ({_MAX_BYTES})")
        raw = path.read_bytes()
    except IsADirectoryError:
        raise RobotNotFound(f"cannot read URDF '{path}': it is a folder") from None
    except OSError as exc:
        raise RobotNotFound(f"cannot read URDF '{path}': {exc.strerror}") from None
    return check_urdf_text(raw, str(path))


def check_urdf_text(raw: bytes | str, source: str) -> UrdfDocument:
    """Check a URDF given as bytes (any declared encoding) or text; see :func:`read_urdf`."""
    data = raw.encode("utf-8") if isinstance(raw, str) else raw
    if b"<!ENTITY" in data or b"<\x00!\x00E\x00N\x00T\x00I\x00T\x00Y" in data:
        raise InvalidURDF(f"{source}: XML entity declarations are not allowed in a URDF (never expanded)")
    try:
        if isinstance(raw, str) and raw.lstrip().startswith("<?xml"):
            # lxml refuses str input that carries an encoding declaration; give it the bytes.
            root = etree.fromstring(data, parser=_PARSER)
        elif isinstance(raw, str):
            root = etree.fromstring(raw, parser=_PARSER)
        else:
            root = etree.fromstring(data, parser=_PARSER)
    except etree.XMLSyntaxError as exc:
        root = _read_undeclared_prefixes(data, exc)
        if root is None:
            raise InvalidURDF(f"{source}: malformed XML: {exc}") from None
    if root.tag != "robot":
        raise InvalidURDF(f"{source}: root element is <{root.tag}>, expected <robot>")
    if any(isinstance(e.tag, str) and e.tag.startswith(_XINCLUDE) for e in root.iter()):
        raise InvalidURDF(f"{source}: XInclude is not supported in a URDF (never expanded)")
    links = root.findall("link")
    if not links:
        raise InvalidURDF(f"{source}: no <link> element")
    link_names = _unique_names(links, "link", source)
    joints = root.findall("joint")
    _unique_names(joints, "joint", source)
    missing: dict[str, tuple[str, ...]] = {}
    for link in links:
        _check_numbers(link, f"link '{link.get('name')}'", source)
    for joint in joints:
        name = joint.get("name")
        kind = joint.get("type")
        if kind not in _KNOWN_KINDS:
            raise InvalidURDF(f"{source}: joint '{name}' has type {kind!r}; URDF types are {list(_KNOWN_KINDS)}")
        for role in ("parent", "child"):
            element = joint.find(role)
            link = None if element is None else element.get("link")
            if link is None:
                raise InvalidURDF(f"{source}: joint '{name}' has no <{role} link=...>")
            if link not in link_names:
                raise InvalidURDF(f"{source}: joint '{name}' names {role} link '{link}', which does not exist")
        _check_numbers(joint, f"joint '{name}'", source)
        if kind in _LIMITED_KINDS:
            lacking = _fill_limit(joint)
            if lacking:
                missing[str(name)] = lacking
    notes = _drop_prefixed(root)
    text = etree.tostring(root, encoding="unicode")
    return UrdfDocument(text, missing, notes)


def _read_undeclared_prefixes(data: bytes, error: etree.XMLSyntaxError):
    """The document, when its only fault is a namespace prefix it never declares (``drake:``); else None.

    urdfdom (tinyxml2) reads such a file and ignores what it does not know, so it is read here too;
    :func:`_drop_prefixed` then removes the prefixed items and says so.
    """
    if "Namespace prefix" not in str(error):
        return None
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False, recover=True)
    try:
        root = etree.fromstring(data, parser=parser)
    except etree.XMLSyntaxError:
        return None
    log = parser.error_log  # this parser's own: only undeclared prefixes, nothing recovered past
    if root is None or not len(log) or any(entry.type_name != "NS_ERR_UNDEFINED_NAMESPACE" for entry in log):
        return None
    return root


def _drop_prefixed(root) -> tuple[str, ...]:
    """Remove elements and attributes of undeclared prefixes (read as ``prefix:name``); one note per prefix."""
    dropped: dict[str, int] = {}
    for element in list(root.iter()):
        if not isinstance(element.tag, str):
            continue
        if ":" in element.tag and not element.tag.startswith("{"):
            prefix = element.tag.split(":", 1)[0]
            dropped[prefix] = dropped.get(prefix, 0) + 1
            parent = element.getparent()
            if parent is not None:
                parent.remove(element)
            continue
        for key in [k for k in element.attrib if ":" in k and not k.startswith("{")]:
            prefix = key.split(":", 1)[0]
            dropped[prefix] = dropped.get(prefix, 0) + 1
            del element.attrib[key]
    return tuple(
        f"{count} elements or attributes of the undeclared namespace prefix '{prefix}:' ignored (as urdfdom does)"
        for prefix, count in sorted(dropped.items())
    )


def _unique_names(elements, what: str, source: str) -> set[str]:
    names: set[str] = set()
    for element in elements:
        name = element.get("name")
        if not name:
            raise InvalidURDF(f"{source}: a <{what}> has no name")
        if name in names:
            raise InvalidURDF(f"{source}: two {what}s are named '{name}'; {what} names must be unique")
        names.add(name)
    return names


def _check_numbers(element, item: str, source: str) -> None:
    for path, attribute, count in _NUMBERS:
        for child in element.findall(path):
            text = child.get(attribute)
            if text is None:
                continue
            parts = text.split()
            try:
                values = [float(part) for part in parts]
            except ValueError:
                values = []
            if len(values) != count or not all(math.isfinite(x) for x in values):
                expected = "a finite number" if count == 1 else f"{count} finite numbers"
                raise InvalidURDF(f'{source}: {item}: <{path} {attribute}="{text}"> must be {expected}')


def _fill_limit(joint) -> tuple[str, ...]:
    """Fill what urdfdom would refuse in a limited joint's <limit>; return what was missing."""
    limit = joint.find("limit")
    if limit is None:
        if joint.get("type") != "continuous":  # urdfdom refuses a bounded joint without one
            etree.SubElement(joint, "limit", effort="0", velocity="0", lower="0", upper="0")
        return ("<limit>",)
    lacking = tuple(name for name in ("effort", "velocity") if limit.get(name) is None)
    for name in lacking:
        limit.set(name, "0")
    return lacking


@contextlib.contextmanager
def quiet_stderr() -> Iterator[list[str]]:
    """Capture what C++ code prints on file descriptor 2 (urdfdom, assimp) into a list of lines."""
    lines: list[str] = []
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr (embedded, pytest capture)
        yield lines
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), fd)
        try:
            yield lines
        finally:
            os.dup2(saved, fd)
            os.close(saved)
            sink.seek(0)
            lines.extend(line.strip() for line in sink.read().decode("utf-8", "replace").splitlines() if line.strip())
