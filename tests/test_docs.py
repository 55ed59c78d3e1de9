"""The README and docs/ as a user on a fresh clone meets them: links that resolve, a short README whose
Quick start is the two make targets, commands that write under results/, nothing outside the clone."""

import re
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = sorted((ROOT / "docs").glob("*.md"))
DOCS = [README, *PAGES]
README_LIMIT_BYTES = 12_000
"""What a user reads first stays short; the reference lives in docs/."""

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
OUTPUT_OPTION = re.compile(r"(?:--out|--record|-o)\s+(\S+)")


def prose_and_code(path: Path) -> tuple[list[str], list[list[str]]]:
    """The lines outside fenced code blocks, and each fenced block's lines."""
    prose, blocks, block = [], [], None
    for line in path.read_text().splitlines():
        if line.lstrip().startswith("```"):
            if block is None:
                block = []
            else:
                blocks.append(block)
                block = None
        elif block is None:
            prose.append(line)
        else:
            block.append(line)
    assert block is None, f"{path.name}: a code block is not closed"
    return prose, blocks


def anchors(path: Path) -> set[str]:
    """GitHub's anchors for the headings of ``path``: lowercase, punctuation dropped, spaces as
    hyphens, a repeated anchor numbered -1, -2, ..."""
    seen, result = Counter(), set()
    for line in prose_and_code(path)[0]:
        match = HEADING.match(line)
        if match:
            slug = re.sub(r"[^\w\- ]", "", match.group(2).lower()).replace(" ", "-")
            result.add(slug if not seen[slug] else f"{slug}-{seen[slug]}")
            seen[slug] += 1
    return result


def links(path: Path) -> list[str]:
    """Link targets in the prose of ``path`` (inline code spans left out: `[low, high]` is no link)."""
    text = "\n".join(re.sub(r"`[^`]*`", "", line) for line in prose_and_code(path)[0])
    return LINK.findall(text)


def section(path: Path, title: str) -> list[str]:
    """The lines under the ``## title`` heading of ``path``, up to the next heading of that level."""
    lines = path.read_text().splitlines()
    start = lines.index(f"## {title}") + 1
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("## ")), len(lines))
    return lines[start:end]


def test_the_pages_exist():
    names = {page.name for page in PAGES}
    assert {"README.md", "model.md", "sumo.md", "studies.md", "fit.md", "highway.md", "ros.md", "safety.md",
            "benchmarks.md"} <= names


@pytest.mark.parametrize("path", DOCS, ids=lambda path: str(path.relative_to(ROOT)))
def test_every_relative_link_points_to_an_existing_file_and_heading(path):
    for target in links(path):
        if re.match(r"[a-z]+:", target):  # https:, mailto:: not this repository's
            continue
        file_part, _, anchor = target.partition("#")
        linked = (path.parent / file_part).resolve() if file_part else path
        assert linked.exists(), f"{path.name}: {target} -> no file {linked}"
        assert linked.is_relative_to(ROOT), f"{path.name}: {target} leaves the repository"
        if anchor:
            assert linked.suffix == ".md", f"{path.name}: {target}: an anchor into a file that is not a page"
            assert anchor in anchors(linked), f"{path.name}: {target}: no such heading in {linked.name}"


def test_every_page_is_linked_from_the_index_and_the_index_from_the_readme():
    index = ROOT / "docs" / "README.md"
    linked = {(index.parent / target.partition("#")[0]).resolve() for target in links(index)}
    assert {page for page in PAGES if page != index} <= linked
    assert "docs/README.md" in links(README)


def test_the_readme_stays_short():
    assert README.stat().st_size < README_LIMIT_BYTES


def test_quick_start_is_make_run_and_make_test():
    _, blocks = prose_and_code(README)
    quick_start = "\n".join(section(README, "Quick start"))
    first_block = next(block for block in blocks if "\n".join(block) in quick_start)
    assert [line.split("#")[0].strip() for line in first_block] == ["make run", "make test"]
    makefile = (ROOT / "Makefile").read_text()
    assert re.search(r"^run:", makefile, re.M) and re.search(r"^test:", makefile, re.M)


@pytest.mark.parametrize("path", DOCS, ids=lambda path: str(path.relative_to(ROOT)))
def test_no_doc_refers_to_files_a_clone_does_not_have(path):
    text = path.read_text()
    for outside in ("../shared", "/work/", "MODEL.md"):
        assert outside not in text, f"{path.name} refers to {outside}"


@pytest.mark.parametrize("path", DOCS, ids=lambda path: str(path.relative_to(ROOT)))
def test_commands_shown_write_under_results(path):
    for block in prose_and_code(path)[1]:
        for line in block:
            if line.lstrip().startswith(("chicken-traffic ", "netconvert ", "python ", ".venv/bin/python ")):
                for output in OUTPUT_OPTION.findall(line.split(" #")[0]):
                    assert output.strip("[]").startswith("results/"), f"{path.name}: {line.strip()}"


def test_the_licence_is_the_one_pyproject_declares():
    import tomllib

    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["license"]["text"]
    licence = (ROOT / "LICENSE").read_text()
    assert declared == "MIT" and licence.startswith("MIT License")
    assert "Copyright (c) 2026 chicken-traffic contributors" in licence
