"""The pages' code blocks, their commands and their Python, for the tests of the docs."""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
"""The pages whose examples are run: the README and every page of docs/."""

SHELL_LANGUAGES = ("bash", "console", "sh", "shell")
"""Fenced blocks of these languages hold shell commands (so do indented blocks)."""


@dataclass(frozen=True)
class Block:
    """A code block of a page.

    Attributes
    ----------
    doc : str
        The page, relative to the repository (``docs/tune.md``).
    line : int
        Line of the page where the block's code starts (1-based).
    language : str
        The fence's language, or ``"indented"`` for a block indented by four spaces.
    text : str
        The code, without the fence or the indentation.
    """

    doc: str
    line: int
    language: str
    text: str


def page_blocks(path: Path) -> list[Block]:
    """Every fenced block and every block indented by four spaces (after a blank line)."""
    lines = path.read_text().splitlines()
    doc = path.relative_to(ROOT).as_posix()
    blocks, k = [], 0
    while k < len(lines):
        fence = re.match(r"^```(\S*)\s*$", lines[k])
        if fence:
            end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
            blocks.append(Block(doc, k + 2, fence.group(1), "\n".join(lines[k + 1:end])))
            k = end + 1
        elif lines[k].startswith("    ") and lines[k].strip() and (k == 0
                                                                  or not lines[k - 1].strip()):
            end = k
            while end < len(lines) and (lines[end].startswith("    ") or not lines[end].strip()):
                end += 1
            blocks.append(Block(doc, k + 1, "indented",
                                "\n".join(line[4:] for line in lines[k:end]).rstrip()))
            k = end
        else:
            k += 1
    return blocks


def shell_commands(block: Block) -> list[tuple[int, tuple[str, ...]]]:
    """The commands of a shell block as (line, words): ``$`` prompts dropped, lines ending
    in a backslash joined, comments dropped, ``a && b`` as two commands."""
    commands, text, first = [], "", None
    for n, raw in enumerate(block.text.splitlines()):
        line = raw.strip().removeprefix("$ ")
        first = n if first is None else first
        if line.endswith("\\"):
            text += line[:-1] + " "
            continue
        text += line
        try:
            words = shlex.split(text, comments=True)
        except ValueError:  # not shell (an unbalanced quote in an output block)
            words = []
        while words:
            cut = words.index("&&") if "&&" in words else len(words)
            commands.append((block.line + first, tuple(words[:cut])))
            words = words[cut + 1:]
        text, first = "", None
    return commands


def command_key(words: tuple[str, ...]) -> str:
    """A command as the tests name it: its words joined by one space (and each word's
    own runs of spaces as one)."""
    return " ".join(" ".join(word.split()) for word in words)


def doc_commands(program: str = "imekf") -> dict[str, list[str]]:
    """Every command of the pages that starts with ``program``, by :func:`command_key`,
    with where it is (``README.md:32``, ...)."""
    found: dict[str, list[str]] = {}
    for path in DOCS:
        for block in page_blocks(path):
            if block.language in SHELL_LANGUAGES or block.language == "indented":
                for line, words in shell_commands(block):
                    if words[0] == program:
                        found.setdefault(command_key(words), []).append(f"{block.doc}:{line}")
    return found


def doc_command_lines() -> dict[str, str]:
    """Every command of the pages, by :func:`command_key`, as a shell line of its words
    (quoted as needed)."""
    return {command_key(words): shlex.join(words) for path in DOCS
            for block in page_blocks(path)
            if block.language in SHELL_LANGUAGES or block.language == "indented"
            for _, words in shell_commands(block)}


def python_blocks() -> dict[str, Block]:
    """Every fenced Python block of the pages, by ``page:line``."""
    return {f"{b.doc}:{b.line}": b for path in DOCS for b in page_blocks(path)
            if b.language == "python"}


@contextlib.contextmanager
def working_in(folder: Path):
    """Run in ``folder`` (the working directory), and come back."""
    before = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(before)


def run_python_block(code: str, folder: Path, where: str) -> tuple[dict, str]:
    """Execute a page's Python in ``folder``; its names and what it printed."""
    names: dict = {"__name__": "__doc_example__"}
    printed = io.StringIO()
    with working_in(folder), contextlib.redirect_stdout(printed):
        exec(compile(code, where, "exec"), names)
    return names, printed.getvalue()
