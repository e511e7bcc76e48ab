"""House rules for the ROS-free core that a linter does not check (issue 16, item 7 and Checks).

- Every public function of every core module (found on disk; the PENDING subpackages aside)
  has a type hint on each parameter and on its return (``__init__`` needs none on its
  return): public means no leading underscore on the function, on its class or on its module.
- No function over 80 lines and no class over 300 lines anywhere in gaze_intent_core, unless a
  comment right above the definition (or its decorators) says why it is long: the comment must
  contain the word "long".

The checks read the source with ``ast`` and import nothing.
"""
import ast
import pathlib

import pytest

CORE = (pathlib.Path(__file__).resolve().parents[1] / "src" / "gaze_intent_core"
        / "gaze_intent_core")

# subpackages whose type hints other changes are adding right now: the type-hint rule skips
# them until those changes land (then this set is emptied); every other module of the core,
# found on disk, is covered
PENDING = set()

MAX_FUNCTION_LINES = 80
MAX_CLASS_LINES = 300


def _core_files():
    """Every Python file of the core, its subpackages found on disk."""
    return sorted(CORE.rglob("*.py"))


def _typed_files():
    """The core's files under the type-hint rule: all but those of the PENDING subpackages."""
    return [p for p in _core_files() if p.relative_to(CORE).parts[0] not in PENDING]


def _unannotated(tree):
    """(qualified name, what lacks a hint) of each public function of a module's syntax tree."""
    found = []

    def visit(body, prefix, in_class):
        for node in body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                visit(node.body, prefix + node.name + ".", True)
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            dunder = node.name.startswith("__") and node.name.endswith("__")
            if node.name.startswith("_") and node.name not in ("__init__", "__call__"):
                continue
            a = node.args
            params = a.posonlyargs + a.args + a.kwonlyargs
            params += [p for p in (a.vararg, a.kwarg) if p is not None]
            if in_class and params and params[0].arg in ("self", "cls") and not _static(node):
                params = params[1:]
            missing = [p.arg for p in params if p.annotation is None]
            if node.returns is None and not (dunder and node.name == "__init__"):
                missing.append("return")
            if missing:
                found.append((prefix + node.name, missing))

    visit(tree.body, "", False)
    return found


def _static(node):
    return any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in node.decorator_list)


def _long_without_reason(source):
    """(name, lines, limit) of each function or class over its limit with no comment saying why."""
    tree = ast.parse(source)
    lines = source.splitlines()
    found = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            limit = MAX_FUNCTION_LINES
        elif isinstance(node, ast.ClassDef):
            limit = MAX_CLASS_LINES
        else:
            continue
        n = node.end_lineno - node.lineno + 1
        if n <= limit:
            continue
        first = min([node.lineno] + [d.lineno for d in node.decorator_list])
        comment = []
        k = first - 2
        while k >= 0 and lines[k].strip().startswith("#"):
            comment.append(lines[k])
            k -= 1
        if "long" not in " ".join(comment).lower():
            found.append((node.name, n, limit))
    return found


def _public_module(path):
    return not any(part.startswith("_") and part != "__init__.py"
                   for part in path.relative_to(CORE).parts)


@pytest.mark.parametrize("path", _typed_files(), ids=lambda p: str(p.relative_to(CORE)))
def test_public_functions_of_the_core_have_type_hints(path):
    if not _public_module(path):
        pytest.skip("private module")
    bad = _unannotated(ast.parse(path.read_text(encoding="utf-8")))
    assert not bad, "%s: public functions without type hints: %s" % (
        path.relative_to(CORE), "; ".join("%s (%s)" % (n, ", ".join(m)) for n, m in bad))


def test_no_long_function_or_class_in_the_core_without_a_reason():
    bad = []
    for path in _core_files():
        for name, n, limit in _long_without_reason(path.read_text(encoding="utf-8")):
            bad.append("%s: %s has %d lines (limit %d)" % (path.relative_to(CORE), name, n, limit))
    assert not bad, "say why in a comment above the definition, or split it: " + "; ".join(bad)


def test_the_rules_cover_every_subpackage_of_the_core_but_the_pending_ones():
    subpackages = {p.parent.relative_to(CORE).parts[0] for p in CORE.glob("*/__init__.py")}
    assert PENDING <= subpackages, "PENDING names no subpackage: %s" % sorted(PENDING - subpackages)
    typed = {p.relative_to(CORE).parts[0] for p in _typed_files()}
    assert typed >= subpackages - PENDING and not typed & PENDING
    assert {"geometry.py", "timing.py", "yaml_file.py"} <= typed
    assert (len(_core_files()) > len(_typed_files())) == bool(PENDING)


def test_the_checks_find_what_they_look_for():
    src = ("def f(a, b: int):\n    pass\n\n\nclass C:\n    def __init__(self, x):\n"
           "        pass\n\n    def g(self) -> None:\n        pass\n\n    def _h(self, y):\n"
           "        pass\n")
    assert _unannotated(ast.parse(src)) == [("f", ["a", "return"]), ("C.__init__", ["x"])]
    body = "\n".join("    x = %d" % k for k in range(MAX_FUNCTION_LINES))
    assert _long_without_reason("def f():\n" + body + "\n") == [("f", 81, 80)]
    assert _long_without_reason("# long: one formula\ndef f():\n" + body + "\n") == []
