"""The package layout's one direction of dependency, read from every module's imports (ast).

core <- gaze_intent_nodes <- teleop_sim_node <- gaze_intent_experiments: a package imports only
itself and the packages to its left; the core imports neither rclpy nor any message package; a node
module never imports another node module (shared code lives beside the nodes, not in one of them);
and each package.xml declares exactly the project packages it imports.
"""
import ast
import re
import sys
import pathlib
import xml.etree.ElementTree as ET

import pytest

SRC = pathlib.Path(__file__).resolve().parents[1] / "src"
ORDER = ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")
# what the core must never import: the ROS client library, message packages, bag readers
ROS_ROOTS = ("rclpy", "rosbags", "rosbag2_py", "rosidl_runtime_py", "builtin_interfaces",
             "ament_index_python", "rcl_interfaces")
NODE_DIRS = {"gaze_intent_nodes": "gaze_intent_nodes.nodes", "teleop_sim_node": "teleop_sim_node.nodes"}


def module_name(package, path):
    parts = list(path.relative_to(SRC / package).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path, module):
    """(imported module, line) for every import in the file, function-local ones included."""
    is_pkg = path.name == "__init__.py"
    base = module.split(".") if is_pkg else module.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                up = base[:len(base) - (node.level - 1)]
                target = ".".join(up + ([node.module] if node.module else []))
            else:
                target = node.module
            yield target, node.lineno
            for alias in node.names:   # `from pkg import module` names a module too
                yield target + "." + alias.name, node.lineno


def all_modules():
    for package in ORDER:
        for path in sorted((SRC / package / package).rglob("*.py")):
            yield package, path, module_name(package, path)


def layout_violations(modules):
    """One line per import against the layout, for modules = [(package, path, module name)]."""
    out = []
    for package, path, module in modules:
        allowed = ORDER[:ORDER.index(package) + 1]
        where = "%s:%%d" % path.relative_to(SRC)
        for target, line in imports(path, module):
            root = target.split(".")[0]
            if root in ORDER and root not in allowed:
                out.append("%s imports %s (%s may import only %s)"
                           % (where % line, target, package, ", ".join(allowed)))
            if package == "gaze_intent_core" and (root in ROS_ROOTS or root.endswith("_msgs")):
                out.append("%s imports %s: the core is ROS-free" % (where % line, target))
            nodes = NODE_DIRS.get(package)
            if nodes and module.startswith(nodes + ".") and target.startswith(tuple(
                    n + "." for n in NODE_DIRS.values())) and not target.startswith(module):
                out.append("%s: node module %s imports node module %s" % (where % line, module, target))
    first = {}   # one line per import statement (`from a import b` also names the module a.b)
    for text in out:
        first.setdefault(text.split(" ")[0], text)
    return sorted(first.values())


def test_every_import_follows_the_layout():
    found = layout_violations(list(all_modules()))
    assert not found, "\n".join(found)


@pytest.mark.parametrize("bad, why", [
    ("gaze_intent_core/gaze_intent_core/x.py", "import rclpy\n"),
    ("gaze_intent_core/gaze_intent_core/x.py", "def f():\n    from gaze_intent_msgs.msg import GazeSample\n"),
    ("gaze_intent_core/gaze_intent_core/x.py", "from gaze_intent_nodes import qos\n"),
    ("gaze_intent_nodes/gaze_intent_nodes/x.py", "def f():\n    import teleop_sim_node.world.sim\n"),
    ("teleop_sim_node/teleop_sim_node/x.py", "from gaze_intent_experiments.datagen import loop\n"),
    ("gaze_intent_nodes/gaze_intent_nodes/nodes/x.py", "from gaze_intent_nodes.nodes.intent_estimator import A\n"),
    ("gaze_intent_nodes/gaze_intent_nodes/nodes/x.py", "from gaze_intent_nodes.nodes import arbitration\n"),
])
def test_the_check_finds_an_import_against_the_layout(tmp_path, monkeypatch, bad, why):
    package = bad.split("/")[0]
    path = tmp_path / bad
    path.parent.mkdir(parents=True)
    path.write_text(why)
    monkeypatch.setattr(sys.modules[__name__], "SRC", tmp_path)
    assert layout_violations([(package, path, module_name(package, path))])


def test_each_package_xml_declares_exactly_the_project_packages_it_imports():
    for package in ORDER:
        used = set()
        for _, path, module in (m for m in all_modules() if m[0] == package):
            used |= {t.split(".")[0] for t, _ in imports(path, module)}
        used = {u for u in used if u in ORDER or u.endswith("_msgs")} - {package}
        root = ET.parse(SRC / package / "package.xml").getroot()
        declared = {e.text for e in root.iter("exec_depend")}
        declared = {d for d in declared if d in ORDER or d.endswith("_msgs")}
        assert used == declared, "%s/package.xml: declares %s, imports %s" % (
            package, sorted(declared), sorted(used))


@pytest.mark.process
def test_docs_architecture_md_is_what_the_code_generates_now():
    """docs/ARCHITECTURE.md's package and topic graphs equal the generator's output (the nodes are
    built in a subprocess: rclpy contexts and DDS participants stay out of this test process)."""
    import subprocess

    r = subprocess.run([sys.executable, "-m", "gaze_intent_experiments.architecture", "--check"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]


def test_render_replaces_only_the_generated_sections():
    from gaze_intent_experiments.architecture import BEGIN, END, render

    text = "intro\n%s\nold\nlines\n%s\nmiddle\n%s\n%s\nend\n" % (
        BEGIN % "packages", END % "packages", BEGIN % "topics", END % "topics")
    out = render(text, {"packages": "P", "topics": "T1\nT2"})
    assert out == "intro\n%s\nP\n%s\nmiddle\n%s\nT1\nT2\n%s\nend\n" % (
        BEGIN % "packages", END % "packages", BEGIN % "topics", END % "topics")
    with pytest.raises(ValueError, match="no section 'topics'"):
        render("intro\n", {"topics": "T"})


# modules another change is rewriting now; the lead empties this after merging them
TOPIC_LITERALS_ALLOWED = {"gaze_intent_experiments/gaze_intent_experiments/datagen/loop.py",
                          "gaze_intent_experiments/gaze_intent_experiments/closed_loop.py",
                          # the core's message-level estimators name the topics they read; the
                          # core may not import bag.schema (direction core -> nodes): open
                          "gaze_intent_core/gaze_intent_core/learned/heatmap_estimator.py"}


def topic_literals(path, names):
    """(line, name) of each string constant in the module that is exactly a topic name; docstrings
    are text and are not counted."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docstrings = {id(n.body[0].value) for n in ast.walk(tree)
                  if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
                  and n.body and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and n.value in names
            and id(n) not in docstrings]


def test_topic_names_come_from_the_one_table():
    from gaze_intent_nodes.bag import schema

    names = {t.topic for t in schema.TOPICS}
    found = ["%s:%d %r" % (path.relative_to(SRC), line, name)
             for _, path, _ in all_modules() if path.name != "schema.py"
             and str(path.relative_to(SRC)) not in TOPIC_LITERALS_ALLOWED
             for line, name in topic_literals(path, names)]
    assert not found, "name these topics by their bag.schema constants:\n" + "\n".join(found)
    # the endpoints the nodes create (docs/ARCHITECTURE.md, held current by the test above)
    doc = (SRC.parent / "docs" / "ARCHITECTURE.md").read_text(encoding="utf-8")
    used = set(re.findall(r"^\| \w+ \| (?:publishes|subscribes) \| `([^`]+)`", doc, re.M))
    assert used and used <= names, "topics of the nodes outside bag.schema.TOPICS: %s" % sorted(used - names)


def test_the_literal_check_finds_a_topic_string(tmp_path):
    path = tmp_path / "m.py"
    path.write_text('"""Publishes "/gaze/aoi"."""\nX = "/gaze/aoi"\nY = "/gaze/aoi: refused"\n')
    assert topic_literals(path, {"/gaze/aoi"}) == [(2, "/gaze/aoi")]
