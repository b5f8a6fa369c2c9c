"""Notebook parameters: refuse a papermill parameter that the notebook does not have.

papermill only warns about a parameter the notebook's `parameters` cell does not define
(`-p profil smoke` runs the default profile), so each notebook calls
`check_parameters(globals())` in the cell after its parameters, before any long work.
papermill puts the injected cell (it starts with the comment "# Parameters") right after the
`parameters` cell; both are in IPython's input history `In`, so the check compares the
names each assigns. Run by hand (no injected cell), it checks nothing.
"""
from __future__ import annotations

import ast
import difflib
from collections.abc import Mapping, Sequence

INJECTED_HEADER = "# Parameters"


class UnknownParameter(ValueError):
    """A parameter was passed that the notebook's parameters cell does not define."""


def assigned_names(source: str) -> list[str]:
    """Names assigned at the top level of cell `source`, in order."""
    names = []
    for node in ast.parse(source).body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(
            node, (ast.AnnAssign, ast.AugAssign)) else []
        for target in targets:
            names += [n.id for n in ast.walk(target) if isinstance(n, ast.Name)]
    return list(dict.fromkeys(names))


def unknown_parameters(history: Sequence[str]) -> tuple[list[str], list[str]]:
    """(unknown, known): names set by the last injected cell in `history` that the cell before
    it (the parameters cell) does not define, and the names it does define."""
    for k in range(len(history) - 1, 0, -1):
        if history[k].lstrip().startswith(INJECTED_HEADER):
            known = assigned_names(history[k - 1])
            return [n for n in assigned_names(history[k]) if n not in known], known
    return [], []


def check_parameters(namespace: Mapping) -> None:
    """Raise `UnknownParameter` naming each passed parameter the notebook does not define
    (with the closest known name) and listing the known ones; an unknown `profile` raises
    `get_profile`'s error."""
    from .profiles import get_profile

    unknown, known = unknown_parameters(list(namespace.get("In", ())))
    if unknown:
        hints = []
        for name in unknown:
            close = difflib.get_close_matches(name, known, n=1)
            hints.append(f"{name!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        raise UnknownParameter(f"unknown notebook parameter {', '.join(hints)}; "
                               f"this notebook's parameters are {', '.join(known)}")
    if "profile" in namespace:
        get_profile(namespace["profile"])
