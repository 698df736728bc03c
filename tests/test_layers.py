"""Imports point down the layers (docs/architecture.md): a module imports only from layers below
its own, or from its own package. Read from the source with ``ast``, every import counted, the
deferred ones inside functions too (they are how a layer would reach up unseen)."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "dualdome"

# Rank of each top-level module or package of dualdome (docs/architecture.md, "Layers").
RANK = {
    "frames": 0, "units": 0, "errors": 0, "paper_tables": 0, "textio": 0, "schema": 0, "interrupt": 0,
    "data_files": 0, "records": 0,
    "vehicle": 1, "gimbal": 1, "facility": 1,
    "geometry": 2,
    "hardware": 3,
    "interface": 4,
    "sim": 5,
    "outputs": 6,
    "studies": 7, "job": 7,
    "console": 8,
    "cli": 9, "__main__": 10,
}


def _unit(parts: tuple[str, ...]) -> str:
    """The layer unit of a module path inside dualdome: its top-level module or package."""
    return parts[0] if parts else "__init__"


def _imports(path: Path, root: Path = SRC):
    """(line, imported dualdome unit) of every import in the module at ``path`` (under ``root``)."""
    rel = path.relative_to(root).with_suffix("").parts
    package = rel[:-1] if rel[-1] != "__init__" else rel[:-1]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - (node.level - 1)] if node.level > 1 else package
                target = base + tuple((node.module or "").split(".")) if node.module else base
                if not node.module:      # "from . import x": a module of the package, or a name of its __init__
                    for alias in node.names:
                        target = root.joinpath(*base, alias.name)
                        is_module = target.is_dir() or target.with_suffix(".py").is_file()
                        yield node.lineno, _unit(base + (alias.name,)) if is_module else _unit(base)
                    continue
                yield node.lineno, _unit(tuple(p for p in target if p))
            elif node.module and node.module.split(".")[0] == "dualdome":
                yield node.lineno, _unit(tuple(node.module.split(".")[1:]))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "dualdome":
                    yield node.lineno, _unit(tuple(alias.name.split(".")[1:]))


MODULES = sorted(p for p in SRC.rglob("*.py") if "_generated" not in p.parts)


def test_every_unit_has_a_rank():
    units = {_unit(p.relative_to(SRC).with_suffix("").parts) for p in MODULES}
    assert units - {"__init__"} <= set(RANK), sorted(units - set(RANK) - {"__init__"})


def _upward(path: Path, root: Path = SRC) -> list[str]:
    own = _unit(path.relative_to(root).with_suffix("").parts)
    if own == "__init__":
        return []
    bad = []
    for line, unit in _imports(path, root):
        if unit in (own, "__init__") or RANK[unit] == RANK[own] == 0:
            continue                              # the foundation's small modules use each other
        if RANK[unit] >= RANK[own]:
            bad.append(f"{path.relative_to(root)}:{line} imports {unit} (layer {RANK[unit]}) from {own} "
                       f"(layer {RANK[own]})")
    return bad


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(SRC)) for p in MODULES])
def test_imports_point_down(path):
    assert _upward(path) == []


def test_the_check_catches_upward_imports(tmp_path):
    # A vehicle-layer module reaching up to sim three ways (relative, absolute, deferred in a
    # function) and one sideways into gimbal; a downward import beside them is fine.
    root = tmp_path / "dualdome"
    (root / "vehicle").mkdir(parents=True)
    bad = root / "vehicle" / "bad.py"
    bad.write_text("from ..frames import dcm_x\nfrom ..sim import simulator\nimport dualdome.sim.recorder\n"
                   "def f():\n    from dualdome.gimbal import kinematics\n    from ..studies import paper\n")
    found = _upward(bad, root)
    assert [x.split(" imports ")[1].split(" ")[0] for x in found] == ["sim", "sim", "gimbal", "studies"], found
