"""The package layout's one direction of dependency, read from every module's imports (ast).

core <- gaze_intent_nodes <- teleop_sim_node <- gaze_intent_experiments: a package imports only
itself and the packages to its left; the core imports neither rclpy nor any message package; a node
module never imports another node module (shared code lives beside the nodes, not in one of them);
and each package.xml declares exactly the project packages it imports.
"""
import ast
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
