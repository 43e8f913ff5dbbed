"""The documentation stands: every Python block of docs/index.md runs on its own, and
every Markdown table in docs/ has as many cells in each row as in its header."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
DOCS = ROOT / "docs"
FENCE = re.compile(r"^\s*(`{3,}|~{3,})\s*([\w+-]*)")
DELIMITER = re.compile(r"^\|?\s*:?-+:?\s*(\|\s*:?-+:?\s*)*\|?$")
PIPE = re.compile(r"(?<!\\)\|")


def fenced_blocks(path: Path) -> list[tuple[int, str, str]]:
    """The fenced code blocks of a Markdown file: (line of the opening fence, language,
    code)."""
    blocks, lines = [], path.read_text().splitlines()
    opened = None
    for number, line in enumerate(lines, start=1):
        match = FENCE.match(line)
        if opened is None and match:
            opened, language, body = (number, match.group(1)), match.group(2), []
        elif opened is not None and line.strip().startswith(opened[1]) \
                and line.strip().strip(opened[1][0]) == "":
            blocks.append((opened[0], language, "\n".join(body) + "\n"))
            opened = None
        elif opened is not None:
            body.append(line)
    assert opened is None, f"{path.name}: the code block opened on line {opened[0]} is not closed"
    return blocks


def prose_lines(path: Path) -> list[tuple[int, str]]:
    """The lines of a Markdown file outside fenced code blocks, with their numbers."""
    inside, kept = None, []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        match = FENCE.match(line)
        if inside is None and match:
            inside = match.group(1)
        elif inside is not None and line.strip().startswith(inside) \
                and line.strip().strip(inside[0]) == "":
            inside = None
        elif inside is None:
            kept.append((number, line))
    return kept


def cells(row: str) -> int:
    """The number of cells of a table row (a pipe escaped as ``\\|`` does not split)."""
    row = row.strip().removeprefix("|")
    if row.endswith("|") and not row.endswith("\\|"):
        row = row[:-1]
    return len(PIPE.split(row))


def tables(path: Path) -> list[tuple[int, list[tuple[int, str]]]]:
    """The tables of a Markdown file: (line of the header, [(line, row), ...]) with the
    header first and the delimiter row left out."""
    lines, found, i = prose_lines(path), [], 0
    while i + 1 < len(lines):
        (number, header), (next_number, delimiter) = lines[i], lines[i + 1]
        if "|" in header and next_number == number + 1 and DELIMITER.match(delimiter.strip()):
            rows, j = [(number, header)], i + 2
            while j < len(lines) and lines[j][1].strip() and "|" in lines[j][1] \
                    and lines[j][0] == lines[j - 1][0] + 1:
                rows.append(lines[j])
                j += 1
            found.append((number, rows))
            i = j
        else:
            i += 1
    return found


INDEX_BLOCKS = [(line, code) for line, language, code in fenced_blocks(DOCS / "index.md")
                if language == "python"]
TABLES = [(path, line, rows) for path in sorted(DOCS.glob("*.md"))
          for line, rows in tables(path)]


def test_index_has_python_blocks():
    assert len(INDEX_BLOCKS) >= 8


@pytest.mark.parametrize("line, code", INDEX_BLOCKS,
                         ids=[f"index.md:{line}" for line, _ in INDEX_BLOCKS])
def test_index_block_runs_on_its_own(line, code, tmp_path, monkeypatch):
    pytest.importorskip("matplotlib").use("Agg")
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": f"index_md_line_{line}"}
    exec(compile(code, f"docs/index.md:{line}", "exec"), namespace)  # noqa: S102 (the docs)


def test_tables_found():
    assert {path.name for path, _, _ in TABLES} >= {"index.md", "precision.md"}


@pytest.mark.parametrize("path, line, rows", TABLES,
                         ids=[f"{path.name}:{line}" for path, line, _ in TABLES])
def test_table_rows_have_the_cells_of_their_header(path, line, rows):
    width = cells(rows[0][1])
    bad = [(number, cells(row)) for number, row in rows[1:] if cells(row) != width]
    assert not bad, (f"{path.name}: the table on line {line} has {width} columns; "
                     + ", ".join(f"line {n} has {c} cells" for n, c in bad))


def test_docs_refer_to_files_of_the_repository():
    for path in [*DOCS.glob("*.md"), ROOT / "benchmarks" / "README.md"]:
        for target in re.findall(r"\]\(([^)#\s]+)", path.read_text()):
            if "://" in target:
                continue
            assert (path.parent / target).exists(), f"{path.name}: link to {target} not found"


OUTSIDE = {"a folder outside": r"\.\./shared|shared/design", "a design note":
           r"VERIFICATION|FORMULATION|ARCHITECTURE\.md", "an issue number": r"(?i)\bissues? #?\d"}


@pytest.mark.parametrize("pattern", OUTSIDE.values(), ids=OUTSIDE.keys())
def test_docs_name_nothing_outside_the_repository(pattern):
    texts = [*DOCS.glob("*.md"), *(ROOT / "examples").glob("*.py"),
             *(ROOT / "benchmarks" / name for name in ("README.md", "bench_precision.py",
                                                      "run_all.py"))]
    hits = [f"{p.relative_to(ROOT)}:{n}" for p in texts
            for n, line in enumerate(p.read_text().splitlines(), start=1)
            if re.search(pattern, line)]
    assert not hits, f"{pattern!r} in " + ", ".join(hits)
