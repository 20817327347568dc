"""Griffe extension of the documentation build: plain-text docstrings render cleanly as Markdown.

The docstrings are plain text with a few reST habits (no docstring style is parsed). Rendered as
Markdown, a line that starts with ``>>>`` would become a nested block quote and a title underlined
with dashes a page heading. This extension, for the rendered text only (never the source):

- wraps every doctest block (from a ``>>>`` line to the next blank line) in a ``pycon`` fence;
- turns a paragraph that ends in ``::`` (the reST marker of the indented literal block after it,
  which Markdown already shows as code) into one that ends in ``:``;
- turns a title underlined with dashes (``Example`` / ``-------``) into a bold line;
- turns a reST role (``:class:`~saltation.core.errors.SceneError` ``) into inline code (``SceneError``).
"""

from __future__ import annotations

import re

import griffe

_LITERAL_MARKER = re.compile(r"(\S)::$")
_ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|obj|exc):`~?([^`]+)`")
_UNDERLINE = re.compile(r"^\s*-{3,}\s*$")


def _role(match: re.Match) -> str:
    target = match.group(1)
    whole = match.group(0)
    return f"`{target.rsplit('.', 1)[-1]}`" if "`~" in whole else f"`{target}`"


def fence_doctests(text: str) -> str:
    """Return ``text`` as Markdown: doctests fenced, ``::`` markers, underlined titles and roles rewritten."""
    out: list[str] = []
    lines = text.splitlines()
    i = 0
    in_fence = False
    while i < len(lines):
        line = lines[i]
        stripped = line.lstrip()
        if stripped.startswith("```"):
            in_fence = not in_fence
        if not in_fence and stripped.startswith(">>>"):
            indent = line[: len(line) - len(stripped)]
            block = []
            while i < len(lines) and lines[i].strip():
                block.append(lines[i])
                i += 1
            if out and out[-1].strip():
                out.append("")
            out.extend([f"{indent}```pycon", *block, f"{indent}```", ""])
            continue
        if not in_fence and i + 1 < len(lines) and _UNDERLINE.match(lines[i + 1]) and stripped \
                and (not out or not out[-1].strip()):
            out.append(f"**{stripped}**")
            i += 2
            continue
        if not in_fence:
            line = _ROLE.sub(_role, line)
            if i + 1 < len(lines) and not lines[i + 1].strip():
                line = _LITERAL_MARKER.sub(r"\1:", line)
        out.append(line)
        i += 1
    return "\n".join(out).rstrip()


class DoctestBlocks(griffe.Extension):
    """Fence the doctest blocks of every docstring griffe loads."""

    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:  # noqa: D102
        docstring = obj.docstring
        if docstring is not None:
            docstring.value = fence_doctests(docstring.value)
