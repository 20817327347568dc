"""Blocks of a Markdown page that are the output of a ``saltation campaign`` command, regenerated or checked.

A page (docs/reproduction.md, say) marks a block with the command that makes it::

    <!-- saltation campaign tables results/paper results/paper-onset -->
    ...the command's output, as it printed it...
    <!-- end -->

``saltation campaign doc-blocks PAGE`` runs each marked command (from the current folder) and writes its
output between the markers; ``--check`` changes nothing and exits with status 1 when a block differs from
what its command prints now, naming the block. So a page's numbers are, by test
(tests/test_reproduction_page.py), what the kept records compute, on any clone. Only the read-only
commands are allowed: ``status`` and the commands a study declares read-only
(:attr:`.study.Command.read_only`; the paper's ``tables``, ``findings``, ``flux-level``,
``d50-profile`` without ``--figure``, ``sensitivity``).

Example::

    saltation campaign doc-blocks docs/reproduction.md            # rewrite the blocks
    saltation campaign doc-blocks docs/reproduction.md --check    # or only compare
"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
from pathlib import Path

from ..core.errors import SceneError

BEGIN = re.compile(r"^<!-- saltation campaign (?P<cmd>.+?) -->\s*$")
END = "<!-- end -->"
#: the subcommands of the campaign machinery that only read a campaign folder and print text (the studies' read-only
#: commands are allowed too: :func:`allowed`)
ALLOWED = ("status",)


def allowed() -> dict[str, tuple[str, ...]]:
    """The read-only commands a block may run -> the options that would make them write (refused)."""
    from .study import available_studies

    out = {name: () for name in ALLOWED}
    for study in available_studies():
        for cmd in study.commands():
            if cmd.read_only:
                out.setdefault(cmd.name, tuple(cmd.writing_options))
    return out


def blocks(text: str) -> list[tuple[int, int, str]]:
    """``(first line, end-marker line, command)`` of every block (line numbers from 0), in order."""
    lines = text.split("\n")
    out = []
    i = 0
    while i < len(lines):
        m = BEGIN.match(lines[i])
        if m:
            try:
                j = next(k for k in range(i + 1, len(lines)) if lines[k].strip() == END)
            except StopIteration:
                raise SceneError("PAGE", m.group(0), f"a block opened on line {i + 1} has no '{END}'") from None
            nested = [k for k in range(i + 1, j) if BEGIN.match(lines[k])]
            if nested:
                raise SceneError("PAGE", lines[nested[0]], f"a block opens on line {nested[0] + 1} inside the block "
                                                           f"of line {i + 1}")
            out.append((i, j, m.group("cmd")))
            i = j
        i += 1
    return out


def command_output(command: str, run) -> str:
    """What ``saltation campaign COMMAND`` prints (its stdout), for a read-only subcommand; a SceneError when the
    command is not allowed or fails. ``run(args)`` runs a campaign command line and returns its exit status
    (``campaign.cli.run_campaign_command``)."""
    args = shlex.split(command)
    ok = allowed()
    writes = ok.get(args[0], ()) if args else ()
    if not args or args[0] not in ok or any(a == w or a.startswith(w + "=") for a in args for w in writes):
        named = ", ".join(name + "".join(f" without {w}" for w in opts) for name, opts in ok.items())
        raise SceneError("PAGE", command, f"expected a read-only campaign command: {named}")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = run(args)
    if rc != 0:
        raise SceneError("PAGE", command, f"the command failed (status {rc}): {err.getvalue().strip()}")
    return out.getvalue().rstrip("\n")


def regenerate(text: str, run) -> tuple[str, list[str]]:
    """The page with every block's content replaced by its command's output (``run``: see
    :func:`command_output`), and the commands whose block changed."""
    lines = text.split("\n")
    changed = []
    for first, end, cmd in reversed(blocks(text)):
        new = command_output(cmd, run).split("\n")
        if lines[first + 1:end] != new:
            changed.append(cmd)
        lines[first + 1:end] = new
    return "\n".join(lines), list(reversed(changed))


def update_page(path, run, check: bool = False) -> list[str]:
    """Regenerate the blocks of the page ``path`` (or, with ``check``, only compare); the commands whose block
    differed. ``run``: see :func:`command_output`."""
    path = Path(path)
    text = path.read_text()
    new, changed = regenerate(text, run)
    if not check and new != text:
        path.write_text(new)
    return changed
