"""A griffe extension: the docstrings' Sphinx roles become the site's cross-references.

The package's docstrings write references the Sphinx way (``:class:`~scara_pin.robot.Robot```,
``:func:`load_robot```, ``:mod:`scara_pin.loop```). mkdocstrings does not read roles, so this
extension rewrites each one, when griffe has loaded the package, into a mkdocs-autorefs
reference (``[Robot][scara_pin.robot.Robot]``):

* a name inside scara_pin is resolved in the scope of the object whose docstring holds it (a bare
  ``:meth:`sample``` in a trajectory's docstring means that class's method, as in Sphinx) and
  linked; a name that resolves to nothing is linked as written, so that ``mkdocs build --strict``
  fails on it: a reference to nothing is a broken reference;
* a name that exists but is not public (``_control``, a constant left out of ``__all__``) is set
  as code: the reference shows public names only, so there is nothing to link to;
* ``:func:`` of a name that is both a submodule and the function the package exports from it
  (``scara_pin.studies.compare``) means the function;
* a name outside scara_pin (numpy, pinocchio, the built-ins) is set as code: the build is
  offline and reads no other project's inventory.

A leading ``~`` shows the last component only, as Sphinx does.
"""

from __future__ import annotations

import builtins
import re
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(mod|class|func|meth|attr|data|exc|obj|const|type):`(~?)([^`<>]+?)`")
PACKAGE = "scara_pin"


def _find(package: griffe.Object, path: str) -> griffe.Object | griffe.Alias | None:
    """The object at ``path`` inside ``package`` (through aliases), or None where there is none."""
    found: griffe.Object | griffe.Alias = package
    for part in path.split(".")[1:]:
        try:
            found = found.members[part]
        except (KeyError, griffe.AliasResolutionError, griffe.CyclicAliasError):
            return None
    return found


def _resolve(obj: griffe.Object, name: str) -> str | None:
    """The full path ``name`` means in the scope of ``obj``, or None where nothing answers to it."""
    if name == PACKAGE or name.startswith(PACKAGE + "."):
        return name
    head, _, rest = name.partition(".")
    try:
        path = obj.resolve(head)
    except griffe.NameResolutionError:
        return None
    return f"{path}.{rest}" if rest else path


def rewrite(package: griffe.Object, obj: griffe.Object, text: str) -> str:
    """``text`` with every Sphinx role replaced by a cross-reference or by code.

    Args:
        package: The loaded scara_pin package, where resolved paths are looked up.
        obj: The object whose docstring ``text`` is: names resolve in its scope.
        text: The docstring.

    Returns:
        The docstring with autorefs references (public names of scara_pin) and code spans (others).
    """

    def replace(match: re.Match[str]) -> str:
        role, short, name = match.group(1), match.group(2) == "~", match.group(3).strip().rstrip("()")
        shown = name.rsplit(".", 1)[-1] if short else name
        path = _resolve(obj, name)
        if path is None:
            if hasattr(builtins, name) or "." in name:
                return f"`{shown}`"  # a built-in, or another package's dotted name
            return f"[`{shown}`][{name}]"  # resolves to nothing: the strict build reports it
        if not (path == PACKAGE or path.startswith(PACKAGE + ".")):
            return f"`{shown}`"
        target = _find(package, path)
        if target is None:
            return f"[`{shown}`][{path}]"  # nothing there: the strict build reports it
        if role != "mod" and target.is_module and target.name in target.members:
            path = f"{path}.{target.name}"  # the function named like its module
        elif not target.is_public:
            return f"`{shown}`"
        return f"[`{shown}`][{path}]"

    return ROLE.sub(replace, text)


class SphinxRoles(griffe.Extension):
    """Rewrites the roles of every docstring of scara_pin once the package is loaded."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Walk the package's own objects (not the aliases: their targets are walked where they live).

        Args:
            pkg: The package griffe has just loaded.
            **kwargs: The loader and what later griffe versions pass.
        """
        if pkg.name != PACKAGE:
            return
        stack: list[griffe.Object] = [pkg]
        while stack:
            obj = stack.pop()
            if obj.docstring is not None:
                obj.docstring.value = rewrite(pkg, obj, obj.docstring.value)
            stack.extend(member for member in obj.members.values() if not member.is_alias)  # type: ignore[misc]
