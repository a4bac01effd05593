"""The shape of the code: no function or method in rodsim/ or cli/ over 80 lines of code
(docstrings, comments and blank lines not counted), and no module over 650 lines (a module
of one idea; the rough guide is 600).  `make lint` runs this too."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 80
MODULE_LIMIT = 650


def code_lines(node: ast.AST, lines: list[str]) -> int:
    body = node.body
    doc = set()
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        doc = set(range(body[0].lineno, body[0].end_lineno + 1))
    return sum(
        1
        for i in range(node.lineno, node.end_lineno + 1)
        if i not in doc and lines[i - 1].strip() and not lines[i - 1].strip().startswith("#")
    )


def long_functions() -> list[str]:
    out = []
    for top in ("rodsim", "cli"):
        for path in sorted((ROOT / top).rglob("*.py")):
            src = path.read_text()
            lines = src.splitlines()
            for node in ast.walk(ast.parse(src)):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    n = code_lines(node, lines)
                    if n > LIMIT:
                        out.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({n})")
    return out


def long_modules() -> list[str]:
    out = []
    for top in ("rodsim", "cli"):
        for path in sorted((ROOT / top).rglob("*.py")):
            n = len(path.read_text().splitlines())
            if n > MODULE_LIMIT:
                out.append(f"{path.relative_to(ROOT)} ({n} lines)")
    return out


def test_no_function_over_80_lines_of_code():
    assert long_functions() == []


def test_no_module_over_650_lines():
    assert long_modules() == []


if __name__ == "__main__":
    import sys

    bad = long_functions() + long_modules()
    print("\n".join(bad) or "no function over 80 lines of code, no module over 650 lines")
    sys.exit(1 if bad else 0)
