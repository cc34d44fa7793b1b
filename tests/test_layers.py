"""The package's layer rule, read from the source: model <- solve <- search <- app.

A module may import from its own layer or a lower one; only app/ may use hydra,
omegaconf or matplotlib, or touch files; no module imports another module's private
(underscore) names; imports sit at the top of a module, not inside functions.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "sombrero_jax"
LAYERS = ("model", "solve", "search", "app")  # lowest first
APP_ONLY = ("hydra", "omegaconf", "matplotlib")  # third-party packages only app/ may import
FILE_MODULES = (
    "pathlib",
    "os",
    "json",
    "csv",
    "shutil",
    "tempfile",
    "io",
    "pickle",
)  # touching files


def _modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out.append((".".join(parts), path))
    return out


def _layer(module: str) -> int:
    """Index in LAYERS; entry points at the top
    (sombrero_jax/__init__, run, collect) rank above app."""
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else len(LAYERS)


def _imports(module: str, path: Path, tree: ast.Module | None = None):
    """(absolute module imported, imported names, node) for every import statement."""
    tree = ast.parse(path.read_text()) if tree is None else tree
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, [], node
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            yield target, [a.name for a in node.names], node


def _top_level_nodes(tree: ast.Module) -> set[int]:
    top = set()
    for node in tree.body:
        top.add(id(node))
        if isinstance(node, ast.If):  # e.g. `if TYPE_CHECKING:` blocks
            top.update(id(n) for n in node.body)
    return top


MODULES = _modules()


def test_the_four_layers_exist():
    for layer in LAYERS:
        assert (PACKAGE / layer / "__init__.py").is_file(), layer


@pytest.mark.parametrize("module,path", MODULES, ids=[m for m, _ in MODULES])
def test_imports_point_down_or_sideways_only(module, path):
    mine = _layer(module)
    bad = []
    for target, names, node in _imports(module, path):
        if not target.startswith("sombrero_jax"):
            continue
        resolved = [target] + [f"{target}.{n}" for n in names]
        # `from ..search import ga` imports the module sombrero_jax.search.ga
        theirs = max(_layer(t) for t in resolved if t.split(".")[:2] == target.split(".")[:2])
        if theirs > mine:
            bad.append(
                f"line {node.lineno}: {module} ({_layer_name(mine)}) "
                f"imports {target} ({_layer_name(theirs)})"
            )
    assert not bad, "\n".join(bad)


def _layer_name(i: int) -> str:
    return LAYERS[i] if i < len(LAYERS) else "entry point"


@pytest.mark.parametrize("module,path", MODULES, ids=[m for m, _ in MODULES])
def test_no_private_names_cross_modules(module, path):
    bad = []
    for target, names, node in _imports(module, path):
        if target.startswith("sombrero_jax") and target != module:
            bad += [
                f"line {node.lineno}: {module} imports {target}.{n}"
                for n in names
                if n.startswith("_")
            ]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(
    "module,path",
    [(m, p) for m, p in MODULES if _layer(m) < LAYERS.index("app")],
    ids=[m for m, _ in MODULES if _layer(m) < LAYERS.index("app")],
)
def test_only_app_uses_hydra_matplotlib_or_files(module, path):
    bad = []
    for target, _, node in _imports(module, path):
        root = target.split(".")[0]
        if root in APP_ONLY or root in FILE_MODULES:
            bad.append(f"line {node.lineno}: {module} imports {target}")
    for node in ast.walk(ast.parse(path.read_text())):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "open"
        ):
            bad.append(f"line {node.lineno}: {module} calls open()")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("module,path", MODULES, ids=[m for m, _ in MODULES])
def test_imports_sit_at_module_level(module, path):
    tree = ast.parse(path.read_text())
    top = _top_level_nodes(tree)
    bad = [
        f"line {node.lineno}: {target}"
        for target, _, node in _imports(module, path, tree)
        if id(node) not in top
    ]
    assert not bad, "\n".join(bad)


def test_the_rule_catches_an_upward_import(tmp_path):
    """The checker itself: a model module importing app is reported."""
    fake = tmp_path / "sombrero_jax" / "model" / "bad.py"
    fake.parent.mkdir(parents=True)
    fake.write_text("from ..app.schema import validate\nfrom .dynamics import _materialise\n")
    ups = [
        t
        for t, _, _ in _imports("sombrero_jax.model.bad", fake)
        if _layer(t) > _layer("sombrero_jax.model.bad")
    ]
    private = [
        n
        for _, names, _ in _imports("sombrero_jax.model.bad", fake)
        for n in names
        if n.startswith("_")
    ]
    assert ups == ["sombrero_jax.app.schema"] and private == ["_materialise"]
