"""lib.rs: the module, its exports, stubs and docstrings."""

import ast
import pydoc
from pathlib import Path

import ins_py
from ins_py import _ins

PACKAGE = Path(ins_py.__file__).parent
CLASSES = (ins_py.Engine, ins_py.Config, ins_py.Trajectory, ins_py.Recording, ins_py.Output, ins_py.TdnnModel,
           ins_py.Simulation)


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
    classes = {n.name: n for n in stub.body if isinstance(n, ast.ClassDef)}

    def stubbed(name):
        body = classes[name].body
        names = {n.name for n in body if isinstance(n, ast.FunctionDef)}
        names |= {n.target.id for n in body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
        for base in classes[name].bases:
            if isinstance(base, ast.Name) and base.id in classes:
                names |= stubbed(base.id)
        return names

    for cls in CLASSES:
        methods = {n for n in dir(cls) if not n.startswith("_")}
        assert methods <= stubbed(cls.__name__), f"{cls.__name__}: not in _ins.pyi: {methods - stubbed(cls.__name__)}"


def test_docstrings_show_in_help():
    assert "GIL released" in pydoc.render_doc(ins_py.Engine)
    assert "ins-cli replay" in pydoc.render_doc(ins_py.replay)
    assert "thesis defaults" in pydoc.render_doc(ins_py.Config)
    assert "MissingFileError" in pydoc.render_doc(ins_py.read)
    assert "names the array" in pydoc.render_doc(ins_py.TdnnModel.load)
    assert "ins-cli train" in pydoc.render_doc(ins_py.train)
    assert "ins-cli simulate" in pydoc.render_doc(ins_py.simulate)
    assert "model" in pydoc.render_doc(ins_py.Engine)
    for name in ins_py.__all__:
        obj = getattr(ins_py, name)
        if callable(obj):
            assert obj.__doc__, f"{name} has no docstring"
    for cls in CLASSES:
        for attr in dir(cls):
            if not attr.startswith("_"):
                assert getattr(cls, attr).__doc__, f"{cls.__name__}.{attr} has no docstring"
