"""The generated parts of docs/ARCHITECTURE.md: the package graph and the topic graph.

    python -m gaze_intent_experiments.architecture            rewrite the generated sections
    python -m gaze_intent_experiments.architecture --check    exit 1 if the file is stale

The package graph is read from each package's package.xml (the project packages it declares;
tests/test_architecture.py holds those equal to the imports). The topic graph is read from the
nodes themselves: every node of the four packages' console scripts is built once with its
config/<node>.yaml, in a context of its own, and its publishers, subscriptions and services are
listed with their types and QoS (named after the profiles of gaze_intent_nodes.qos), so that the
document cannot drift from the code; bag_player is left out: it publishes what its bag holds.
Building a node does not spin it: nothing is published.
"""
import argparse
import ast
import importlib
import os
import re
import sys
import tempfile
import xml.etree.ElementTree as ET

REPO = os.path.abspath(os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "..", ".."))
DOC = os.path.join(REPO, "docs", "ARCHITECTURE.md")
PACKAGES = ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")
BEGIN = "<!-- generated: %s (python -m gaze_intent_experiments.architecture) -->"
END = "<!-- end: %s -->"
# rclpy's own endpoints on every node: not part of the project's topic contract
INFRA_TOPICS = ("/rosout", "/parameter_events")
# nodes whose endpoints are those of the bag they play, not of the code
REPLAYS = ("bag_player",)
INFRA_SERVICE = re.compile(r"/(describe|get|list|set)_parameters(_atomically)?$"
                           r"|/get_parameter_types$|/get_type_description$")


def package_deps(package):
    """The project packages (and message packages) `package` declares in its package.xml."""
    root = ET.parse(os.path.join(REPO, "src", package, "package.xml")).getroot()
    return [e.text for e in root.iter("exec_depend")
            if e.text in PACKAGES or e.text == "gaze_intent_msgs"]


def package_graph():
    """Markdown: a mermaid graph of the declared dependencies (an arrow points at what is used)."""
    lines = ["```mermaid", "graph BT"]
    for package in PACKAGES:
        for dep in package_deps(package):
            lines.append("    %s --> %s" % (package, dep))
    lines.append("```")
    return "\n".join(lines)


def console_scripts(package):
    """[(executable, module)] of the package's setup.py entry points."""
    tree = ast.parse(open(os.path.join(REPO, "src", package, "setup.py"), encoding="utf-8").read())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and re.match(r"^\w+ = [\w.]+:main$", node.value):
            exe, target = node.value.split(" = ")
            out.append((exe, target.split(":")[0]))
    return out


def qos_name(profile, topic):
    """The project QoS profile `profile` is (the topic's own kind first: some kinds are equal), or
    that profile with the depth it has (the recorder deepens each queue), or its fields."""
    from gaze_intent_nodes import qos
    from gaze_intent_nodes.bag.schema import TOPIC_BY_NAME

    named = [("ESTIMATE_QOS", qos.ESTIMATE_QOS)] + [(k.upper(), v) for k, v in qos.BY_KIND.items()]
    spec = TOPIC_BY_NAME.get(topic)
    if spec is not None:
        named.sort(key=lambda item: item[0] != spec.qos.upper())
    for name, known in named:
        if profile == known:
            return name
    for name, known in named:
        if (profile.durability, profile.reliability, profile.deadline) == (
                known.durability, known.reliability, known.deadline):
            return "%s, depth %d" % (name, profile.depth)
    return "depth %d, %s, %s" % (profile.depth, profile.reliability.name.lower(),
                                 profile.durability.name.lower())


def type_name(cls):
    module = cls.__module__.split(".")[0]
    return "%s/%s" % (module, cls.__name__)


def node_endpoints(exe, module, workdir):
    """(publishers, subscriptions, services) of the node `exe`: [(name, type, QoS or '')]."""
    import rclpy

    params = os.path.join(REPO, "config", exe + ".yaml")
    args = ["--ros-args"] + (["--params-file", params] if os.path.exists(params) else [])
    args += {"bag_recorder": ["-p", "output:=" + os.path.join(workdir, "recorded")],
             "live_view": ["-p", "port:=0"]}.get(exe, [])
    mod = importlib.import_module(module)
    factory = _node_class(mod)
    rclpy.init(args=args)
    try:
        node = factory()
        try:
            pubs = [_endpoint(p) for p in node.publishers if p.topic_name not in INFRA_TOPICS]
            subs = [_endpoint(s) for s in node.subscriptions if s.topic_name not in INFRA_TOPICS]
            srvs = [(s.srv_name, type_name(s.srv_type), "") for s in node.services
                    if not INFRA_SERVICE.search(s.srv_name)]
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()
    return sorted(pubs), sorted(subs), sorted(srvs)


def _endpoint(e):
    """(topic, type, QoS name) of a publisher or subscription."""
    return e.topic_name, type_name(e.msg_type), qos_name(e.qos_profile, e.topic_name)


def _node_class(mod):
    """The rclpy Node subclass a node module defines (its main() runs exactly that one)."""
    from rclpy.node import Node

    classes = [v for v in vars(mod).values()
               if isinstance(v, type) and issubclass(v, Node) and v is not Node
               and v.__module__ == mod.__name__]
    if len(classes) != 1:
        raise RuntimeError("%s defines %d Node classes, expected one"
                           % (mod.__name__, len(classes)))
    return classes[0]


def topic_graph():
    """Markdown: per node its endpoints (a table) and a mermaid graph node -> topic -> node."""
    rows, edges, topics = [], [], set()
    with tempfile.TemporaryDirectory() as workdir:
        nodes = [(exe, module) for package in PACKAGES for exe, module in console_scripts(package)
                 if exe not in REPLAYS]
        for exe, module in sorted(nodes):
            pubs, subs, srvs = node_endpoints(exe, module, workdir)
            for kind, items in (("publishes", pubs), ("subscribes", subs), ("serves", srvs)):
                for name, typ, q in items:
                    rows.append("| %s | %s | `%s` | %s | %s |" % (exe, kind, name, typ, q))
                    if kind != "serves" and (kind, exe) != ("subscribes", "bag_recorder"):
                        topics.add(name)
                    if kind == "publishes":
                        edges.append("    %s --> %s" % (exe, _topic_id(name)))
                    elif kind == "subscribes" and exe != "bag_recorder":
                        edges.append("    %s --> %s" % (_topic_id(name), exe))
    graph = ["```mermaid", "graph LR"]
    graph += ["    %s([%s])" % (_topic_id(t), t) for t in sorted(topics)]
    graph += sorted(set(edges))
    graph.append("```")
    table = ["| node | | name | type | QoS |", "|---|---|---|---|---|"] + rows
    return "\n".join(graph) + "\n\n" + "\n".join(table)


def _topic_id(topic):
    return "t_" + topic.strip("/").replace("/", "__")


def render(text, sections):
    """`text` with each generated section replaced by its new content."""
    for name, body in sections.items():
        begin, end = BEGIN % name, END % name
        pattern = re.compile(re.escape(begin) + r"\n(?:.*?\n)?" + re.escape(end), re.S)
        if not pattern.search(text):
            raise ValueError("%s: no section %r (a line '%s' ... '%s')" % (DOC, name, begin, end))
        text = pattern.sub(lambda _m: begin + "\n" + body + "\n" + end, text)
    return text


def sections():
    return {"packages": package_graph(), "topics": topic_graph()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if docs/ARCHITECTURE.md is stale")
    a = ap.parse_args(argv)
    with open(DOC, encoding="utf-8") as f:
        old = f.read()
    new = render(old, sections())
    if a.check:
        if new != old:
            print("%s is stale: run python -m gaze_intent_experiments.architecture" % DOC,
                  file=sys.stderr)
            return 1
        return 0
    if new != old:
        with open(DOC, "w", encoding="utf-8") as f:
            f.write(new)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
