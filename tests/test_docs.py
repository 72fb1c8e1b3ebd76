"""The documentation runs: every fenced ``python``, ``bash``/``sh`` and ``console`` block of
README.md and docs/*.md is executed, and every relative link points to a file that exists.

- ``python`` blocks run as ``sys.executable -c BLOCK``, in a temporary directory that holds a
  copy of ``problems/``;
- ``bash`` and ``sh`` blocks run with ``bash -e`` there, with this interpreter's folder first
  on PATH (so ``python`` is the one running the tests);
- ``console`` blocks: each line starting with ``$ `` is a command, run the same way, and the
  lines after it are what it prints: they must match, wall times excepted (the ``build``,
  ``solve`` and ``total`` seconds of a status line, the last cell of a table whose last
  column is a time);
- a block whose fence follows ``<!-- not run: REASON -->`` is not run (it must say why, and
  at most ``MAX_NOT_RUN`` blocks may be); ``<!-- slow: REASON -->`` marks it ``slow``
  (deselected by default; ``pytest -m slow`` runs it, as CI does);
- other blocks (``text``, ``yaml``, ...) are not run; a fence without a language is an error,
  since a command could hide in it unrun.

Each block is its own test, named by file and index (``docs/cli.md:3``), so a failure names
the block; the message gives its line.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINKED = [*PAGES, ROOT / "results" / "README.md"]  # pages whose links are checked
RUN = {"python": "python", "bash": "shell", "sh": "shell", "console": "console"}
MAX_NOT_RUN = 8
TIMEOUT = 600  # s, per block
FRONT_PAGE_LIMIT = 8 * 1024
VENV = "python3 -m venv .venv && . .venv/bin/activate && "
QUICKSTART = (
    VENV + "pip install -e . && python -m capaman_nlp solve --model complete",
    VENV + "pip install -e '.[test]' && python -m pytest -q",
)

FENCE = re.compile(r"^```(?P<lang>[^\s`]*)\s*$")
MARK = re.compile(r"^<!--\s*(?P<kind>not run|slow)\s*:?(?P<reason>.*?)-->\s*$")


@dataclass
class Block:
    """One fenced block: its page, index among the runnable-language blocks of that page
    (``None`` for the others), first line, language, text and the mark before it.
    """

    page: Path
    index: int | None
    line: int
    lang: str
    text: str
    mark: str | None = None  # "not run" or "slow"
    reason: str = ""

    @property
    def name(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.index}"


def blocks(page: Path) -> list[Block]:
    """Every fenced block of ``page``, in order."""
    lines = page.read_text().split("\n")
    out: list[Block] = []
    i, runnable = 0, 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        start, lang = i, m["lang"]
        i += 1
        body = []
        while i < len(lines) and lines[i].strip() != "```":
            body.append(lines[i])
            i += 1
        if i == len(lines):
            raise AssertionError(
                f"{page.relative_to(ROOT)}:{start + 1}: a fence that is never closed"
            )
        i += 1
        mark = MARK.match(lines[start - 1].strip()) if start else None
        index = None
        if lang in RUN:
            index, runnable = runnable, runnable + 1
        out.append(
            Block(
                page,
                index,
                start + 1,
                lang,
                "\n".join(body) + "\n",
                mark["kind"] if mark else None,
                mark["reason"].strip() if mark else "",
            )
        )
    return out


ALL = [b for page in PAGES for b in blocks(page)]
RUNNABLE = [b for b in ALL if b.lang in RUN]


def _params() -> list:
    out = []
    for b in RUNNABLE:
        if b.mark == "not run":
            continue
        marks = [pytest.mark.slow] if b.mark == "slow" else []
        out.append(pytest.param(b, id=b.name, marks=marks))
    return out


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    shutil.copytree(ROOT / "problems", tmp_path / "problems")
    return tmp_path


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    env["MPLBACKEND"] = "Agg"
    return env


def _run(args: list[str], cwd: Path, block: Block) -> subprocess.CompletedProcess[str]:
    r = subprocess.run(args, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, (
        f"{block.name} (line {block.line}) exited {r.returncode}:\n{block.text}\n"
        f"--- stdout\n{r.stdout[-3000:]}\n--- stderr\n{r.stderr[-3000:]}"
    )
    return r


_SECONDS = re.compile(r"\b(build|solve|total) [0-9.]+ s\b")


def _without_times(lines: list[str]) -> list[str]:
    """Lines with wall times masked (see the module doc); trailing blanks removed."""
    out, timed = [], False
    for line in (x.rstrip() for x in lines):
        line = _SECONDS.sub(r"\1 <t> s", line)
        if line.startswith("|"):
            cells = line.strip("|").split("|")
            if not timed and "time" in cells[-1] and "[s]" in cells[-1]:
                timed = True  # the header of a table whose last column is a time
            elif timed and not set(cells[-1].strip()) <= set(":-"):
                line = "|" + "|".join(cells[:-1]) + "| <t> |"
        else:
            timed = False
        out.append(line)
    while out and not out[-1]:
        out.pop()
    return out


def _console(block: Block) -> list[tuple[str, list[str]]]:
    """(command, expected output lines) of each ``$ `` line of a console block."""
    steps: list[tuple[str, list[str]]] = []
    for line in block.text.rstrip("\n").split("\n"):
        if line.startswith("$ "):
            steps.append((line[2:], []))
        else:
            assert steps, (
                f"{block.name} (line {block.line}): a console block starts with a '$ ' command"
            )
            steps[-1][1].append(line)
    return steps


@pytest.mark.parametrize("block", _params())
def test_block_runs(block: Block, workdir: Path) -> None:
    kind = RUN[block.lang]
    if kind == "python":
        _run([sys.executable, "-c", block.text], workdir, block)
    elif kind == "shell":
        _run(["bash", "-e", "-c", block.text], workdir, block)
    else:
        for command, expected in _console(block):
            got = _run(["bash", "-e", "-c", command], workdir, block).stdout.split("\n")
            assert _without_times(got) == _without_times(expected), (
                f"{block.name} (line {block.line}): `{command}` "
                "no longer prints what the page shows"
            )


def test_every_block_has_a_language() -> None:
    bare = [f"{b.page.relative_to(ROOT)}:{b.line}" for b in ALL if not b.lang]
    assert not bare, f"fences without a language (use text for output and formulas): {bare}"


def test_skipped_blocks_say_why_and_are_few() -> None:
    skipped = [b for b in RUNNABLE if b.mark == "not run"]
    for b in [b for b in ALL if b.mark]:
        assert b.reason, (
            f"{b.page.relative_to(ROOT)}:{b.line}: <!-- {b.mark}: REASON --> needs a reason"
        )
        assert b.lang in RUN, (
            f"{b.page.relative_to(ROOT)}:{b.line}: <!-- {b.mark} --> on a block that never runs"
        )
    assert len(skipped) <= MAX_NOT_RUN, (
        f"{len(skipped)} blocks are not run: {[b.name for b in skipped]}"
    )
    assert len(RUNNABLE) - len(skipped) >= 10, "the pages should show examples that run"


def test_marks_stand_before_a_fence() -> None:
    for page in PAGES:
        lines = page.read_text().split("\n")
        for i, line in enumerate(lines):
            if MARK.match(line.strip()):
                nxt = lines[i + 1] if i + 1 < len(lines) else ""
                assert FENCE.match(nxt) and nxt.strip() != "```", (
                    f"{page.relative_to(ROOT)}:{i + 1}: "
                    "a run mark must stand on the line before a fence"
                )


def test_front_page() -> None:
    """Small, with the Quickstart lines CI and checkers copy, exactly."""
    text = (ROOT / "README.md").read_text()
    assert len(text.encode()) <= FRONT_PAGE_LIMIT, f"README.md is {len(text.encode())} bytes"
    assert "\n## Quickstart\n" in text
    for line in QUICKSTART:
        assert f"\n{line}\n" in text, line


# ------------------------------------------------------------------------------- links
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_CODE = re.compile(r"`[^`\n]*`")


def _prose(page: Path, code: bool = False) -> str:
    """The page without its fenced blocks and (unless ``code``) its inline code: links
    there are not links.
    """
    lines, out, inside = page.read_text().split("\n"), [], False
    for line in lines:
        if line.startswith("```"):
            inside = not inside
            continue
        if not inside:
            out.append(line if code else _CODE.sub("", line))
    return "\n".join(out)


def anchors(page: Path) -> set[str]:
    """GitHub's anchors of the headings of ``page`` (lower case, punctuation dropped,
    spaces to hyphens, repeats numbered).
    """
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(page, code=True).split("\n") if page.suffix == ".md" else []:
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        slug = re.sub(r"[^\w\- ]", "", m[1].lower().replace("`", "")).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _links() -> list:
    out = []
    for page in LINKED:
        for target in _LINK.findall(_prose(page)):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                continue
            out.append(pytest.param(page, target, id=f"{page.relative_to(ROOT)}->{target}"))
    return out


@pytest.mark.parametrize("page,target", _links())
def test_relative_link_exists(page: Path, target: str) -> None:
    path, _, anchor = target.partition("#")
    dest = (page.parent / path).resolve() if path else page
    assert dest.exists(), f"{page.relative_to(ROOT)}: link to {target}: no such file"
    if anchor and dest.suffix == ".md":
        assert anchor in anchors(dest), (
            f"{page.relative_to(ROOT)}: link to {target}: no such heading"
        )


def test_every_docs_page_is_in_the_table_of_contents() -> None:
    toc = {
        Path(t.partition("#")[0]).name for t in _LINK.findall(_prose(ROOT / "docs" / "README.md"))
    }
    missing = [
        p.name for p in (ROOT / "docs").glob("*.md") if p.name != "README.md" and p.name not in toc
    ]
    assert not missing, f"docs/README.md does not list {missing}"


def test_yaml_blocks_parse() -> None:
    """The problem and study snippets are YAML, whatever else they show."""
    for b in (b for b in ALL if b.lang == "yaml"):
        try:
            yaml.safe_load(b.text)
        except yaml.YAMLError as exc:
            raise AssertionError(f"{b.page.relative_to(ROOT)}:{b.line}: not YAML: {exc}") from None


def _sections(page: Path) -> dict[str, str]:
    """``## heading`` -> the text under it, up to the next ``## ``."""
    out: dict[str, str] = {}
    name = ""
    for line in page.read_text().split("\n"):
        if line.startswith("## "):
            name = line[3:].strip()
            out[name] = ""
        elif name:
            out[name] += line + "\n"
    return out


def test_every_command_and_option_is_in_cli_md() -> None:
    """docs/cli.md has a section per command that names each of its options (argparse's own
    list).
    """
    import argparse

    from capaman_nlp.cli_args import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    sections = _sections(ROOT / "docs" / "cli.md")
    for command, parser in sub.choices.items():
        assert command in sections, f"docs/cli.md has no section ## {command}"
        for action in parser._actions:
            names = action.option_strings or [action.dest]
            if "--help" in names:
                continue
            shown = [
                n
                for n in names
                if (n if n.startswith("-") else n.upper()) in sections[command]
                or n.upper() + "_DIR" in sections[command]
                or n.upper() + ".yaml" in sections[command]
            ]
            assert shown, f"docs/cli.md, ## {command}: {names[0]} is not described"
