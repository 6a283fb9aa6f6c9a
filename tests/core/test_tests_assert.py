"""Every test can fail: each test function holds an assert, a pytest.raises or
pytest.warns, an assert_* call (numpy.testing), or a call of a function of its
module or of tests/helpers/ that asserts; no assert is an `or` with a
constant operand (it would always pass)."""
from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parent.parent


def _name(call: ast.Call) -> str:
    f = call.func
    return f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")


def _asserting_functions(tree: ast.Module) -> set[str]:
    """Names of the functions and methods in `tree` that hold an assert statement."""
    return {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)
            and any(isinstance(m, ast.Assert) for m in ast.walk(n))}


def _test_functions(tree: ast.Module):
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
            yield node
        elif isinstance(node, ast.ClassDef) and node.name.startswith("Test"):
            yield from (m for m in node.body if isinstance(m, ast.FunctionDef) and m.name.startswith("test_"))


def _checks(fn: ast.FunctionDef, asserting: set[str]) -> bool:
    for n in ast.walk(fn):
        if isinstance(n, ast.Assert):
            return True
        if isinstance(n, ast.Call):
            name = _name(n)
            if name.startswith("assert") or name in ("raises", "warns") or name in asserting:
                return True
    return False


def test_every_test_function_asserts():
    helpers = set().union(*(_asserting_functions(ast.parse(f.read_text())) for f in (TESTS / "helpers").glob("*.py")))
    assert "make_tiny_db" in helpers, helpers
    files = sorted(TESTS.rglob("test_*.py"))
    assert len(files) > 30, files
    unchecked = []
    for f in files:
        tree = ast.parse(f.read_text())
        asserting = helpers | _asserting_functions(tree)
        unchecked += [f"{f.relative_to(TESTS)}::{fn.name}" for fn in _test_functions(tree) if not _checks(fn, asserting)]
    assert not unchecked, f"test functions that check nothing: {unchecked}"


def test_no_assert_is_an_or_with_a_constant():
    always = []
    for f in sorted(TESTS.rglob("*.py")):
        for n in ast.walk(ast.parse(f.read_text())):
            if isinstance(n, ast.Assert) and isinstance(n.test, ast.BoolOp) and isinstance(n.test.op, ast.Or) \
                    and any(isinstance(v, ast.Constant) for v in n.test.values):
                always.append(f"{f.relative_to(TESTS)}:{n.lineno}")
    assert not always, f"asserts that cannot fail: {always}"
