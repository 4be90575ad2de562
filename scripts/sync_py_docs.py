#!/usr/bin/env python3
"""Write the Python docstrings of the type stub into the bindings' Rust doc comments.

The stub (py/python/fruitcount/_fruitcount.pyi) is the one source of every docstring of the
package. Each `// py-doc: NAME` line in py/src/*.rs (NAME a function, a class, or
`Class.member`) is followed by the `///` lines of NAME's docstring; this script rewrites them.
py/tests/test_docs.py checks that `help()` shows exactly the stub's text.

Run after editing a docstring:  python3 scripts/sync_py_docs.py
"""
import ast
import inspect
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
STUB = ROOT / "py" / "python" / "fruitcount" / "_fruitcount.pyi"


def docstrings():
    tree = ast.parse(STUB.read_text())
    docs = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            if (d := ast.get_docstring(node)) is not None:
                docs[node.name] = d
        if isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and (d := ast.get_docstring(item)) is not None:
                    docs[f"{node.name}.{item.name}"] = d
    return docs


def main():
    docs = docstrings()
    used, missing = set(), []
    marker = re.compile(r"^(\s*)// py-doc: (\S+)\s*$")
    for path in sorted((ROOT / "py" / "src").glob("*.rs")):
        lines = path.read_text().split("\n")
        out, k = [], 0
        while k < len(lines):
            m = marker.match(lines[k])
            out.append(lines[k])
            k += 1
            if not m:
                continue
            while k < len(lines) and lines[k].strip().startswith("///"):
                k += 1
            indent, name = m.groups()
            if name not in docs:
                missing.append(f"{path.name}: {name}")
                continue
            used.add(name)
            for line in inspect.cleandoc(docs[name]).split("\n"):
                out.append(f"{indent}/// {line}".rstrip())
        path.write_text("\n".join(out))
    unused = sorted(set(docs) - used)
    if missing or unused:
        for m in missing:
            print(f"no docstring in the stub for {m}", file=sys.stderr)
        for u in unused:
            print(f"the stub's {u} has no `// py-doc:` line in py/src", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
