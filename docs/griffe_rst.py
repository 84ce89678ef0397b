r"""Griffe extension for the API reference: the reST roles of egws's docstrings, rewritten for Markdown.

egws's numpy-style docstrings state their math in reST, the Sphinx way (``.. math::`` blocks and ``:math:`...```
roles), and name other objects with ``:func:``, ``:class:``, ... roles. mkdocstrings renders Markdown, so before
the docstrings are parsed this extension turns

- a ``.. math::`` block into ``\[ ... \]`` and ``:math:`x``` into ``\(x\)`` (pymdownx.arithmatex, generic);
- ``:func:`~egws.mesh.load_object``` into ```load_object``` and ``:class:`egws.Contact``` into
  ```egws.Contact``` (a code span; ``~`` keeps the last component, as in Sphinx).

Only griffe's copy of the docstrings is rewritten, not egws's source. mkdocs.yml loads it with
``extensions: [docs/griffe_rst.py:ReSTRoles]``.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

MATH_ROLE = re.compile(r":math:`([^`]+)`")
XREF_ROLE = re.compile(r":(?:func|class|meth|attr|data|mod|obj|exc|const):`(~?)([^`]+)`")
MATH_DIRECTIVE = re.compile(r"^(?P<indent>[ \t]*)\.\. math::[ \t]*(?P<inline>.*)$")


def _reference(match: re.Match[str]) -> str:
    short, target = match.groups()
    return f"`{target.rsplit('.', 1)[-1] if short else target}`"


def _math_blocks(text: str) -> str:
    lines = text.splitlines()
    out: list[str] = []
    k = 0
    while k < len(lines):
        directive = MATH_DIRECTIVE.match(lines[k])
        if directive is None:
            out.append(lines[k])
            k += 1
            continue
        indent = directive["indent"]
        body = [directive["inline"]] if directive["inline"].strip() else []
        k += 1
        while k < len(lines) and (not lines[k].strip() or len(lines[k]) - len(lines[k].lstrip()) > len(indent)):
            body.append(lines[k].strip())
            k += 1
        while body and not body[-1]:
            body.pop()
        if out and out[-1].strip():
            out.append("")
        out += [f"{indent}\\[", *(f"{indent}{line}" for line in body if line), f"{indent}\\]", ""]
    return "\n".join(out)


def to_markdown(text: str) -> str:
    """The docstring ``text`` with its reST math and cross-reference roles rewritten for Markdown."""
    text = _math_blocks(text)
    text = MATH_ROLE.sub(lambda m: f"\\({m.group(1)}\\)", text)
    return XREF_ROLE.sub(_reference, text)


class ReSTRoles(griffe.Extension):
    """Rewrite every docstring of the loaded package before mkdocstrings parses it."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Visit the package's objects (not aliases) once it is loaded."""
        self._rewrite(pkg)

    def _rewrite(self, obj: griffe.Object) -> None:
        if obj.docstring is not None:
            obj.docstring.value = to_markdown(obj.docstring.value)
        for member in obj.members.values():
            if not member.is_alias:
                self._rewrite(member)
