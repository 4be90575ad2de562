"""The docstrings ``help()`` shows are the type stub's, word for word: the stub is their one
source (``scripts/sync_py_docs.py`` writes them into the bindings), and this test fails when
the two drift apart."""

import ast
import inspect
from pathlib import Path

import fruitcount
from fruitcount import _fruitcount

STUB = Path(fruitcount.__file__).with_name("_fruitcount.pyi")


def stub_docstrings():
    tree = ast.parse(STUB.read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out[node.name] = ast.get_docstring(node)
            if isinstance(node, ast.ClassDef):
                for item in node.body:
                    if isinstance(item, ast.FunctionDef):
                        out[f"{node.name}.{item.name}"] = ast.get_docstring(item)
    return out


def test_every_public_name_has_its_docstring():
    docs = stub_docstrings()
    for name in fruitcount.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(fruitcount, name)
        if getattr(obj, "__module__", "").startswith("fruitcount._scale"):
            # Written in Python: the docstring is in the source, the one place it is written.
            doc = inspect.getdoc(obj)
            for section in ("Args:", "Returns:", "Raises:", "Example:"):
                assert section in doc, (name, section)
        else:
            assert docs.get(name), f"{name} has no docstring in the stub"


def test_help_shows_the_stub_docstrings():
    wrong = []
    for name, doc in stub_docstrings().items():
        assert doc, f"{name} has no docstring in the stub"
        owner, _, member = name.partition(".")
        obj = getattr(_fruitcount, owner)
        if member:
            obj = getattr(obj, member)
        if inspect.cleandoc(obj.__doc__ or "") != inspect.cleandoc(doc):
            wrong.append(name)
    assert not wrong, f"docstrings differ from the stub (run scripts/sync_py_docs.py): {wrong}"


def test_count_fruits_help_has_its_arguments_and_an_example():
    doc = inspect.getdoc(fruitcount.count_fruits)
    for section in ("Args:", "Returns:", "Raises:", "Example:", "depth:", "FileNotFoundError"):
        assert section in doc
    assert "See the type stub" not in doc
