"""lib.rs: the module, its exports, stubs and docstrings."""

import ast
import pydoc
from pathlib import Path

import ins_py
from ins_py import _ins

PACKAGE = Path(ins_py.__file__).parent


def test_everything_native_is_exported():
    native = {n for n in dir(_ins) if not n.startswith("_")} | {"__version__"}
    assert native == set(ins_py.__all__)
    assert ins_py.__version__.count(".") == 2


def test_stubs_and_py_typed_ship_with_the_package():
    assert (PACKAGE / "py.typed").is_file()
    stub = ast.parse((PACKAGE / "_ins.pyi").read_text())
    declared = {n.name for n in stub.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    declared |= {t.id for n in stub.body if isinstance(n, ast.AnnAssign) for t in [n.target] if isinstance(t, ast.Name)}
    missing = {n for n in ins_py.__all__} - declared
    assert not missing, f"not in _ins.pyi: {missing}"
    for cls in (ins_py.Engine, ins_py.Config, ins_py.Trajectory, ins_py.Recording, ins_py.Output):
        methods = {n for n in dir(cls) if not n.startswith("_")}
        stub_cls = next(n for n in stub.body if isinstance(n, ast.ClassDef) and n.name == cls.__name__)
        stubbed = {n.name for n in stub_cls.body if isinstance(n, ast.FunctionDef)}
        stubbed |= {n.target.id for n in stub_cls.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
        assert methods <= stubbed, f"{cls.__name__}: not in _ins.pyi: {methods - stubbed}"


def test_docstrings_show_in_help():
    assert "GIL released" in pydoc.render_doc(ins_py.Engine)
    assert "ins-cli replay" in pydoc.render_doc(ins_py.replay)
    assert "thesis defaults" in pydoc.render_doc(ins_py.Config)
    assert "MissingFileError" in pydoc.render_doc(ins_py.read)
    for name in ins_py.__all__:
        obj = getattr(ins_py, name)
        if callable(obj):
            assert obj.__doc__, f"{name} has no docstring"
    for cls in (ins_py.Engine, ins_py.Trajectory, ins_py.Output, ins_py.Config, ins_py.Recording):
        for attr in dir(cls):
            if not attr.startswith("_"):
                assert getattr(cls, attr).__doc__, f"{cls.__name__}.{attr} has no docstring"
