"""The package surface: the stub lists exactly what the compiled module has,
docstrings everywhere, py.typed shipped."""

import ast
import dataclasses
import importlib.resources
from pathlib import Path

import pytest

import rmp

STUBS = Path(__file__).resolve().parents[1] / "python" / "rmp"
#: Each public module and its stub.
MODULES = [(rmp, STUBS / "__init__.pyi"), (rmp.control, STUBS / "control.pyi")]


def stub_members(stub: Path):
    tree = ast.parse(stub.read_text())
    classes = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            classes[node.name] = {
                n.name for n in node.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
            } | {n.target.id for n in node.body if isinstance(n, ast.AnnAssign)} | {
                n.name for n in node.body if isinstance(n, ast.ClassDef)
            }
    return classes


@pytest.mark.parametrize("module, stub", MODULES)
def test_every_public_name_is_stubbed(module, stub):
    tree = ast.parse(stub.read_text())
    stubbed = {n.name for n in tree.body if isinstance(n, ast.ClassDef)}
    stubbed |= {t.id for n in tree.body if isinstance(n, (ast.AnnAssign,)) for t in [n.target]}
    stubbed |= {t.id for n in tree.body if isinstance(n, ast.Assign) for t in n.targets}
    stubbed |= {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    stubbed |= {a.asname for n in tree.body if isinstance(n, ast.ImportFrom) for a in n.names if a.asname}
    public = set(module.__all__)
    assert public <= stubbed, f"not in the stub: {public - stubbed}"


@pytest.mark.parametrize("module, stub", MODULES)
def test_stub_matches_module(module, stub):
    for cls_name, members in stub_members(stub).items():
        cls = getattr(module, cls_name)
        public = {n for n in [*vars(cls), *getattr(cls, "__annotations__", {})] if not n.startswith("_")}
        if dataclasses.is_dataclass(cls):
            public |= {f.name for f in dataclasses.fields(cls)}
        assert members - {"__init__"} >= public, f"{cls_name}: not in the stub: {public - members}"
        assert public >= {m for m in members if not m.startswith("_")}, f"{cls_name}: stub lists missing members"


@pytest.mark.parametrize("module, stub", MODULES)
def test_docstrings_everywhere(module, stub):
    assert module.__doc__
    for cls_name in stub_members(stub):
        cls = getattr(module, cls_name)
        assert cls.__doc__
        for name in vars(cls):
            if not name.startswith("_") and name != "coordinate_names":
                assert getattr(cls, name).__doc__, f"{cls_name}.{name} has no docstring"


def test_py_typed_installed():
    files = importlib.resources.files("rmp")
    assert files.joinpath("py.typed").is_file()
    assert files.joinpath("__init__.pyi").is_file()
    assert files.joinpath("control.pyi").is_file()


def test_version():
    assert rmp.__version__.count(".") == 2
