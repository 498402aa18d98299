"""The type stubs (__init__.pyi) and docstrings cover the module: every
public name, and every public method and property of its classes."""

import ast
import inspect
from pathlib import Path

import paintbake as pb

STUBS = Path(pb.__file__).with_name("__init__.pyi")


def stub_tree():
    tree = ast.parse(STUBS.read_text())
    names, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            names.add(node.target.id)
        if isinstance(node, ast.ClassDef):
            members[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)} | {
                n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}
    return names, members


def public(obj):
    return {n for n in dir(obj) if not n.startswith("_")}


def test_every_module_name_has_a_stub():
    names, _ = stub_tree()
    missing = {n for n in public(pb) if not inspect.ismodule(getattr(pb, n))} - names
    assert missing == set()
    assert (STUBS.parent / "py.typed").exists()


def test_every_class_member_has_a_stub_and_a_docstring():
    _, members = stub_tree()
    for cls in (pb.Mesh, pb.Subdiv, pb.Scene, pb.Sampler, pb.Camera):
        assert cls.__doc__, cls
        own = {n for n in public(cls) if n not in ("count", "index")}
        assert own - members[cls.__name__] == set(), cls.__name__
        for name in own:
            assert getattr(cls, name).__doc__, f"{cls.__name__}.{name}"
    for function in (pb.bake, pb.render, pb.grid_uv, pb.version):
        assert function.__doc__
