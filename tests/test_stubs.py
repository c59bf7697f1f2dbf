"""The stubs of the native module (python/cram/_cram.pyi), which the type checkers and the API
reference read, agree with the runtime: stubtest checks the signatures in CI; here, that each
class's `__init__` (what the reference shows) repeats its `__new__` (what stubtest checks)."""

from __future__ import annotations

import ast
from pathlib import Path

STUB = Path(__file__).resolve().parent.parent / "python" / "cram" / "_cram.pyi"


def _classes() -> dict[str, dict[str, ast.FunctionDef]]:
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    return {
        node.name: {f.name: f for f in node.body if isinstance(f, ast.FunctionDef)}
        for node in tree.body
        if isinstance(node, ast.ClassDef)
    }


def _params(f: ast.FunctionDef) -> list[str]:
    args = f.args
    defaults = [None] * (len(args.args) - len(args.defaults)) + list(args.defaults)
    out = [
        f"{a.arg}: {ast.unparse(a.annotation) if a.annotation else ''} = {ast.unparse(d) if d else ''}"
        for a, d in zip(args.args, defaults)
    ]
    return out[1:]  # without cls / self


def test_init_repeats_new():
    classes = _classes()
    constructed = {name: fs for name, fs in classes.items() if "__new__" in fs}
    assert {"ElasticArm", "RigidArm", "Cram", "Controller", "Learner"} <= set(constructed)
    for name, fs in constructed.items():
        assert "__init__" in fs, f"{name}: no __init__ for the reference"
        assert _params(fs["__init__"]) == _params(fs["__new__"]), name


def test_the_check_can_fail():
    two = ast.parse("def __new__(cls, a: int = 1): ...\ndef __init__(self, a: int = 2): ...").body
    assert _params(two[0]) != _params(two[1])  # type: ignore[arg-type]


# -- docstrings: one text, in the binding's doc comments and in the stubs ----------------------
#: The native classes that `cram` exports: their docstrings are the reference's.
PUBLIC_NATIVE = ("ElasticArm", "RigidArm", "Cram", "Controller")


def _stub_docs() -> dict[tuple[str, str | None], str]:
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    out: dict[tuple[str, str | None], str] = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            if (doc := ast.get_docstring(node)) is not None:
                out[(node.name, None)] = doc
            for f in node.body:
                if isinstance(f, ast.FunctionDef) and (doc := ast.get_docstring(f)) is not None:
                    out[(node.name, f.name)] = doc
    return out


def test_stub_docstrings_are_the_runtime_docstrings():
    """The stubs (read by the API reference and by editors) carry the docstrings of the
    binding's doc comments (what `help()` shows), word for word, for every public member."""
    import inspect

    from cram import _cram

    stub = _stub_docs()
    missing, differ = [], []
    for cls_name in PUBLIC_NATIVE:
        cls = getattr(_cram, cls_name)
        members = [None] + [m for m in vars(cls) if not m.startswith("_")]
        for member in members:
            runtime = inspect.getdoc(cls if member is None else getattr(cls, member))
            written = stub.get((cls_name, member))
            where = cls_name if member is None else f"{cls_name}.{member}"
            if written is None:
                missing.append(where)
            elif inspect.cleandoc(written) != inspect.cleandoc(runtime or ""):
                differ.append(where)
    assert not missing, f"public native members without a docstring in the stubs: {missing}"
    assert not differ, f"stub docstrings that differ from the runtime's (edit both): {differ}"


def test_native_docstrings_have_google_sections():
    """One docstring style: a member that takes arguments lists them under `Args:`."""
    stub = _stub_docs()
    classes = _classes()
    bare = []
    for (cls_name, member), doc in stub.items():
        if cls_name not in PUBLIC_NATIVE or member is None:
            continue
        f = classes[cls_name][member]
        takes = [a.arg for a in f.args.args if a.arg not in ("self", "cls")]
        if takes and "Args:" not in doc:
            bare.append(f"{cls_name}.{member}")
        for arg in takes if "Args:" in doc else ():
            if f"    {arg}:" not in doc:
                bare.append(f"{cls_name}.{member}({arg})")
    assert not bare, f"arguments not documented under Args: {bare}"


def test_python_api_docstrings_list_their_arguments():
    """One docstring style across the reference: every public callable of `cram` written in
    Python that takes arguments lists them under `Args:` (a class may do so for its
    constructor; a dataclass lists its fields under `Attributes:`)."""
    import inspect

    import cram

    bare = []

    def check(where: str, fn: object, doc: str | None) -> None:
        try:
            params = [p for p in inspect.signature(fn).parameters if p not in ("self", "cls")]  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return
        if params and "Args:" not in (doc or "") and "Attributes:" not in (doc or ""):
            bare.append(where)

    for name in cram.__all__:
        obj = getattr(cram, name)
        if isinstance(obj, type):
            if obj.__module__ == "cram._cram" or issubclass(obj, BaseException):
                continue  # the native classes: test_stub_docstrings_are_the_runtime_docstrings
            if "__init__" in vars(obj):
                check(f"{name}()", obj.__init__, (obj.__doc__ or "") + (obj.__init__.__doc__ or ""))
            for member, value in vars(obj).items():
                fn = value.__func__ if isinstance(value, (classmethod, staticmethod)) else value
                if not member.startswith("_") and inspect.isfunction(fn):
                    check(f"{name}.{member}", fn, fn.__doc__)
        elif inspect.isfunction(obj):
            check(name, obj, obj.__doc__)
    assert not bare, f"public callables whose arguments are not listed under Args: {bare}"
