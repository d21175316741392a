"""The module's surface: docstrings on every public function, class, method and property, type stubs
(_anamorph.pyi) that name exactly what the compiled module offers, and the package's exports."""

import ast
from pathlib import Path

import anamorph
import anamorph._anamorph as core

STUB = Path(anamorph.__file__).with_name("_anamorph.pyi")


def public(names):
    return {n for n in names if not n.startswith("_")}


def described(obj):
    # pybind11 puts the signature on the first line; a docstring must add text after it.
    doc = getattr(obj, "__doc__", None) or ""
    if isinstance(obj, property) or isinstance(obj, type):
        return bool(doc.strip())
    return any(line.strip() for line in doc.splitlines()[1:])


def test_everything_has_a_docstring():
    missing = []
    for name in public(dir(core)):
        obj = getattr(core, name)
        if isinstance(obj, type):
            if not described(obj):
                missing.append(name)
            for attr, value in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if not described(getattr(value, "__func__", value)):
                    missing.append(f"{name}.{attr}")
        elif callable(obj) and not described(obj):
            missing.append(name)
    assert not missing, f"no docstring: {missing}"


def test_stubs_match_the_module():
    tree = ast.parse(STUB.read_text())
    stub_top, stub_members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            stub_top.add(node.name)
        if isinstance(node, ast.ClassDef):
            members = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    members.add(item.name)
                elif isinstance(item, ast.AnnAssign):
                    members.add(item.target.id)
            stub_members[node.name] = public(members)
    module_top = {n for n in public(dir(core)) if callable(getattr(core, n))}
    assert stub_top == module_top
    for cls, members in stub_members.items():
        actual = public(vars(getattr(core, cls)))
        if issubclass(getattr(core, cls), Exception):
            continue
        assert members == actual, (cls, members ^ actual)


def test_package_exports():
    assert set(anamorph.__all__) == public(dir(core)) | {"deform", "__version__"}
    assert anamorph.__version__.count(".") == 2
    assert anamorph.__doc__ and "anamorph.InputError" in anamorph.__doc__
