"""The README's tour runs as written, and the results it prints in its comments are the results it gets."""

from __future__ import annotations

import ast
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def _claims(block: str) -> list[tuple[int, str, object]]:
    """(line index, expression, value) for each line ``expression  # literal`` of ``block``: a bare
    expression statement whose comment is a Python literal, the value the README says it has."""
    out = []
    for i, line in enumerate(block.splitlines()):
        code, sep, comment = line.partition("#")
        if not sep or not code.strip() or code.startswith((" ", "\t")):
            continue
        try:
            value = ast.literal_eval(comment.strip())
            (stmt,) = ast.parse(code).body
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            continue
        if isinstance(stmt, ast.Expr):
            out.append((i, code.strip(), value))
    return out


def test_claims_parser_finds_literal_comments_only():
    block = 'x = 1   # one\nx + 1   # 2\nx       # the value\nf(x)    # {"a": s}\n(x, x)  # (1, 1)\n'
    assert _claims(block) == [(1, "x + 1", 2), (4, "(x, x)", (1, 1))]


def _run(blocks: list[str]) -> dict[str, object]:
    """Run the blocks in one namespace (later blocks continue the tour), checking each claim on the way."""
    namespace: dict[str, object] = {}
    for b, block in enumerate(blocks):
        lines = block.splitlines()
        done = 0
        for i, expression, value in _claims(block):
            exec(compile("\n".join(lines[done : i + 1]), str(README), "exec"), namespace)
            done = i + 1
            found = eval(expression, namespace)
            assert found == value, f"README block {b}: {expression} is {found!r}, not {value!r}"
        exec(compile("\n".join(lines[done:]), str(README), "exec"), namespace)
    return namespace


def test_readme_python_blocks_run_and_print_what_they_say():
    """Every block runs, and each ``expression  # literal`` line evaluates to that literal after the lines
    above it; among them the flocking example's ``(1.0, 0.0, True)`` (arrival rate, incursions,
    separation kept)."""
    blocks = _blocks()
    assert blocks, "the README has no python example"
    claims = [c for block in blocks for c in _claims(block)]
    assert any(c[2] == (1.0, 0.0, True) and "arrival_rate" in c[1] for c in claims), (
        "the flocking example's printed result is no longer in the README"
    )
    namespace = _run(blocks)
    assert namespace["route"].length > 0
    # The same trip (the last goal is (14, 2)): the optimum is never longer.
    assert namespace["best"].length <= namespace["route"].length + 1e-9
