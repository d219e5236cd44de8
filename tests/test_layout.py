"""The layout reads as the architecture: no import cycle between subpackages, scripts import the
installed package (no sys.path edits)."""
import ast
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _unit(module):
    """The subpackage (or top-level module) of legged_srl, or deploy, a dotted module name is in."""
    parts = module.split(".")
    if parts[0] == "deploy":
        return "deploy"
    if parts[0] != "legged_srl":
        return None
    return parts[1] if len(parts) > 1 else "legged_srl"


def import_edges():
    """{(unit, unit it imports)} over every import of legged_srl/ and deploy/, lazy ones included."""
    edges = set()
    for top in ("legged_srl", "deploy"):
        for folder, _, files in os.walk(os.path.join(ROOT, top)):
            for f in files:
                if not f.endswith(".py"):
                    continue
                path = os.path.join(folder, f)
                package = os.path.relpath(folder, ROOT).replace(os.sep, ".")
                module = package if f == "__init__.py" else f"{package}.{f[:-3]}"
                here = _unit(module) if module != "legged_srl" else "legged_srl"
                for node in ast.walk(ast.parse(open(path).read())):
                    if isinstance(node, ast.ImportFrom):
                        base = package.split(".")[:len(package.split(".")) - node.level + 1] if node.level else []
                        target = ".".join(base + ([node.module] if node.module else []))
                        # "from legged_srl import observation": the module imported is the name's
                        names = [f"{target}.{a.name}" for a in node.names] if target == "legged_srl" else [target]
                    elif isinstance(node, ast.Import):
                        names = [a.name for a in node.names]
                    else:
                        continue
                    for name in names:
                        there = _unit(name)
                        if there and there != here:
                            edges.add((here, there))
    return edges


def test_no_import_cycle_between_subpackages():
    edges = import_edges()
    assert ("envs", "sim") in edges and ("eval", "envs") in edges   # the walk sees imports at all
    graph = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
    cycles = []
    for start in graph:
        stack = [(start, [start])]
        while stack:
            node, path = stack.pop()
            for nxt in graph.get(node, ()):
                if nxt == start:
                    cycles.append(path + [nxt])
                elif nxt not in path:
                    stack.append((nxt, path + [nxt]))
    assert not cycles, cycles


def test_deploy_and_the_numpy_layers_import_no_higher_layer():
    edges = import_edges()
    low = {"math": set(), "ik": {"math"}, "slip": {"math", "ik"}, "observation": {"math"}, "contact": {"math"},
           "deploy": {"math", "ik", "slip", "observation"}}
    for unit, allowed in low.items():
        assert {b for a, b in edges if a == unit} <= allowed, unit


def test_scripts_do_not_edit_sys_path():
    for f in os.listdir(os.path.join(ROOT, "scripts")):
        if f.endswith(".py"):
            assert "sys.path" not in open(os.path.join(ROOT, "scripts", f)).read(), f
