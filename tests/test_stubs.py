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
