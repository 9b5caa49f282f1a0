"""The package surface: the stub lists exactly what the compiled module has,
docstrings everywhere, py.typed shipped."""

import ast
import dataclasses
import importlib.resources
from pathlib import Path

import rmp

STUB = Path(__file__).resolve().parents[1] / "python" / "rmp" / "__init__.pyi"


def stub_members():
    tree = ast.parse(STUB.read_text())
    classes = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            classes[node.name] = {
                n.name for n in node.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
            } | {n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}
    return classes


def test_every_public_name_is_stubbed():
    tree = ast.parse(STUB.read_text())
    stubbed = {n.name for n in tree.body if isinstance(n, ast.ClassDef)}
    stubbed |= {t.id for n in tree.body if isinstance(n, (ast.AnnAssign,)) for t in [n.target]}
    stubbed |= {t.id for n in tree.body if isinstance(n, ast.Assign) for t in n.targets}
    stubbed |= {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    public = set(rmp.__all__)
    assert public <= stubbed, f"not in the stub: {public - stubbed}"


def test_stub_matches_module():
    for cls_name, members in stub_members().items():
        cls = getattr(rmp, cls_name)
        public = {n for n in vars(cls) if not n.startswith("_")}
        if dataclasses.is_dataclass(cls):
            public |= {f.name for f in dataclasses.fields(cls)}
        assert members - {"__init__"} >= public, f"{cls_name}: not in the stub: {public - members}"
        assert public >= {m for m in members if not m.startswith("_")}, f"{cls_name}: stub lists missing members"


def test_docstrings_everywhere():
    assert rmp.__doc__
    for cls_name in stub_members():
        cls = getattr(rmp, cls_name)
        assert cls.__doc__
        for name in vars(cls):
            if not name.startswith("_") and name != "coordinate_names":
                assert getattr(cls, name).__doc__, f"{cls_name}.{name} has no docstring"


def test_py_typed_installed():
    files = importlib.resources.files("rmp")
    assert files.joinpath("py.typed").is_file()
    assert files.joinpath("__init__.pyi").is_file()


def test_version():
    assert rmp.__version__.count(".") == 2
