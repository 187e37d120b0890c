"""The shape of the code (issue 11), read from the source by the AST: compiled functions
take few arguments (records instead of loose arrays), modules import only downwards (no
circle between files or between the package's folders), no module takes another's
private names, and only the tests and ``bench`` use the plain-Python twins."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src" / "sarsalab"
#: "no compiled function takes more than about 12 arguments" (issue 11)
MAX_ARGS = 12


def _modules() -> dict[str, ast.Module]:
    """Dotted module name -> its parsed source, for every module of the package."""
    out = {}
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = ast.parse(path.read_text(), str(path))
    return out


MODULES = _modules()


def _is_njit(dec: ast.expr) -> bool:
    target = dec.func if isinstance(dec, ast.Call) else dec
    name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
    return name in ("njit", "jit")


def _compiled_functions():
    for mod, tree in MODULES.items():
        for node in ast.walk(tree):  # nested kernels (made per layout) included
            if isinstance(node, ast.FunctionDef) and any(map(_is_njit, node.decorator_list)):
                a = node.args
                n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
                n += bool(a.vararg) + bool(a.kwarg)
                yield mod, node.name, node.lineno, n


def test_every_compiled_function_takes_at_most_12_arguments():
    found = list(_compiled_functions())
    assert len(found) > 80  # the walk sees the kernels (a test that cannot fail is no test)
    over = [f"{m}.{name} (line {ln}): {n}" for m, name, ln, n in found if n > MAX_ARGS]
    assert not over, "compiled functions with more than 12 arguments: " + "; ".join(over)


def _imports(mod: str, tree: ast.Module) -> list[tuple[str, list[str]]]:
    """``(module imported, names taken from it)`` of every import in ``mod``, lazy ones
    inside functions included, resolved to modules of the package."""
    out = []
    pkg = mod if mod in MODULES and _is_package(mod) else mod.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names if a.name.startswith("sarsalab")]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            if not base.startswith("sarsalab"):
                continue
            names = [a.name for a in node.names]
            subs = [n for n in names if f"{base}.{n}" in MODULES]
            out += [(f"{base}.{n}", []) for n in subs]
            out.append((base, [n for n in names if n not in subs]))
    return [(m, names) for m, names in out if m in MODULES]


def _is_package(mod: str) -> bool:
    return (SRC.parent / Path(*mod.split(".")) / "__init__.py").exists()


def _graph(key) -> dict[str, set[str]]:
    g: dict[str, set[str]] = {}
    for mod, tree in MODULES.items():
        for dep, _names in _imports(mod, tree):
            a, b = key(mod), key(dep)
            if a != b and not b.startswith(a + "."):  # a package may import its own modules
                g.setdefault(a, set()).add(b)
    return g


def _cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on, comps = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return comps


def _folder(mod: str) -> str:
    """The package's top-level part a module belongs to (``sarsalab.envs``, ...)."""
    return ".".join(mod.split(".")[:2])


@pytest.mark.parametrize("level", ["module", "folder"])
def test_no_import_circle(level):
    g = _graph((lambda m: m) if level == "module" else _folder)
    assert any(g.values())
    assert not _cycles(g), f"import circles between {level}s: {_cycles(g)}"


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_module_takes_private_names_of_another():
    taken = [
        f"{mod} takes {dep}.{n}"
        for mod, tree in MODULES.items()
        for dep, names in _imports(mod, tree)
        for n in names
        if n.startswith("_") and not n.startswith("__") and dep != mod
    ]
    assert not taken, "; ".join(taken)


def test_no_module_reads_private_names_through_another_module():
    """``from sarsalab.report import robot as rep4`` then ``rep4._helper(...)``: the same
    as importing the private name."""
    found = []
    for mod, tree in MODULES.items():
        aliases = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("sarsalab"):
                for a in node.names:
                    if f"{node.module}.{a.name}" in MODULES:
                        aliases[a.asname or a.name] = f"{node.module}.{a.name}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.startswith("sarsalab") and a.asname:
                        aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in aliases
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
            ):
                found.append(f"{mod} reads {aliases[node.value.id]}.{node.attr}")
    assert not found, "; ".join(sorted(set(found)))


def test_only_bench_uses_the_plain_twins():
    users = sorted(
        mod
        for mod, tree in MODULES.items()
        if not mod.startswith("sarsalab.reference")
        and any(dep.startswith("sarsalab.reference") for dep, _ in _imports(mod, tree))
    )
    assert users == ["sarsalab.bench"]


def test_one_table_of_policy_ids():
    """Every family's behaviour policies are names of sarsalab.policy's one table, with its
    ids; each family refuses the others' naming what it accepts."""
    from sarsalab import policy
    from sarsalab.agents import linear
    from sarsalab.agents.agent import Agent
    from sarsalab.agents.features import DiscreteTable
    from sarsalab.learners.tabular import TableParams
    from sarsalab.validation import ConfigError

    assert len(set(policy.POLICIES.values())) == len(policy.POLICIES)
    assert linear.POLICIES == {n: policy.POLICIES[n] for n in policy.AGENT_POLICIES}
    assert set(policy.TABULAR_POLICIES) | set(policy.AGENT_POLICIES) == set(policy.POLICIES)
    with pytest.raises(ConfigError, match="boltzmann, uniform, greedy"):
        TableParams(policy="epsilon-greedy")
    with pytest.raises(ConfigError, match="boltzmann, epsilon-greedy, greedy"):
        Agent(2, DiscreteTable(4), policy="uniform")
