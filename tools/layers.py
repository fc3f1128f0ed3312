"""The package's floors and rooms, checked from its source (no import of the package).

A *room* is a top-level module of birod_ocp (`problem.py` is the room `problem`) or a subpackage
(`sweep/` is the room `sweep`); `birod_ocp/__init__.py` is the room `__init__`. FLOORS below is
the one declaration of the rooms, bottom to top. Every import of a module of the package is read
with `ast`: module level, inside functions, under `if TYPE_CHECKING:`, and by name (a call given
a module's dotted name as a string, e.g. `importlib.import_module("birod_ocp.x")`). The rules:

- every module is in a declared room;
- no import runs from a room to a room on a higher floor (whatever its kind: an import inside a
  function or only for type checkers still points the wrong way);
- no cycle between rooms (rooms on one floor may import each other one way only);
- no import of `Problem` inside a function, the old way to dodge a cycle (the package's own
  `__init__.__getattr__` is the lazy public API, and exempt).

    python tools/layers.py              # the floors, rooms and room-level imports, then violations
    python tools/layers.py --check      # exit 1 and list the violations, if any
    python tools/layers.py --markdown   # the floor table that docs/architecture.md includes
    python tools/layers.py --draw docs/architecture.png   # the picture, drawn with matplotlib
"""
from __future__ import annotations

import argparse
import ast
import sys
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "birod_ocp"

# Bottom to top: (floor name, {room: what it holds}); a subpackage's room is written with its "/".
# A room may import rooms on its own floor or below. Declared rooms that do not exist (yet) are
# allowed; modules in undeclared rooms are not.
FLOORS: tuple[tuple[str, dict[str, str]], ...] = (
    ("kernels", {
        "errors": "SceneError: where (file, key path, line), what was expected, what arrived",
        "version": "the package version, from its metadata",
        "progress": "progress of long runs: a tqdm bar on a terminal, else log lines",
        "words": "words and numbers in messages: plural, at_accuracy",
        "threads": "one thread policy for every linear-algebra library",
        "kinematics": "planar birod kinematics and stress resultants",
        "growth": "growth and gluing kinematics in s0 = S0-",
        "laws": "the sub-rods' tension laws",
        "roots": "small numerical kernels: a bracketed root, tanh-sinh quadrature",
        "result": "SolveResult and classify: status, message, success",
        "expr": "safe arithmetic expressions for scene values; NLP parameters in them",
    }),
    ("transcription", {"colloc/": "collocation schemes, the BVP, its transcription, Newton and IPOPT"}),
    ("continuation", {"continuation/": "paths, step control, the steppers behind one Stepper interface"}),
    ("physics", {"models/": "line, planar, spatial: unknowns, laws, ends, guesses, balance checks; the registry"}),
    ("scene and checks", {
        "scene/": "the validated, frozen scene: schema, fields, loader, parameters",
        "stability/": "the index of an equilibrium (second variation of the energy); descend",
    }),
    ("output", {
        "post/": "result files, figures, exports, the run directory",
        "cli_common": "what the commands share: scene arguments, the written-files report",
        "templates/": "the commented scene templates of `birod new`",
    }),
    ("accuracy", {"accuracy/": "error estimates, mesh refinement, accuracy studies"}),
    ("strategy", {"strategy/": "beyond one solve: cold start, load continuation, homotopy, refinement, "
                               "solve settings, branch listing, deflation"}),
    ("problem", {"problem": "Problem: build once, solve(p, guess), results"}),
    ("sweep", {"sweep/": "parameter sweeps: the driver, records, checkpoints, bifurcation plots"}),
    ("drivers", {
        "atlas/": "atlases: many solves over a grid, engines, the table",
        "design/": "design: an objective over scene parameters, adjoint gradients",
    }),
    ("public API", {"__init__": "birod_ocp's lazy public names"}),
    ("command line", {"cli": "`birod`: the parser and the exit codes of every command",
                      "cli_commands": "the table of subcommands: names, arguments, the module that runs each",
                      "commands/": "solve, accuracy, validate, new: each command's module"}),
)
KINDS = ("module", "function", "type-checking", "by-name")


@dataclass(frozen=True)
class Import:
    """One import of a module of the package. target: the module imported (a name imported from
    a package's `__init__` has that package as target); names: the names bound from it (empty for
    a module imported whole); scope: `<module>` or the enclosing function's qualified name."""

    source: str
    path: str
    line: int
    target: str
    names: tuple[str, ...]
    kind: str
    scope: str


@dataclass(frozen=True)
class Violation:
    """key: stable across edits (no line numbers), for lists of known violations; text: the
    message with file and line."""

    rule: str
    key: str
    text: str


def modules(package: Path) -> dict[str, Path]:
    """{dotted module name: file} of every module of the package."""
    out = {}
    for p in sorted(package.rglob("*.py")):
        parts = [package.name, *p.relative_to(package).with_suffix("").parts]
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def room(module: str) -> str:
    parts = module.split(".")
    return "__init__" if len(parts) == 1 else parts[1]


class _Reader(ast.NodeVisitor):
    """Collects the in-package imports of one module, with their kind and scope."""

    def __init__(self, module: str, path: Path, known: dict[str, Path], rel: str) -> None:
        self.module, self.known, self.rel = module, known, rel
        self.package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        self.root = module.split(".")[0]
        self.scopes: list[str] = []
        self.functions = 0
        self.type_checking = 0
        self.found: list[Import] = []

    def _kind(self) -> str:
        return "type-checking" if self.type_checking else "function" if self.functions else "module"

    def _add(self, node: ast.AST, target: str, names: tuple[str, ...], kind: str | None = None) -> None:
        scope = ".".join(self.scopes) if self.functions else "<module>"
        self.found.append(Import(self.module, self.rel, node.lineno, target, names, kind or self._kind(), scope))

    def _scoped(self, node, is_function: bool) -> None:
        self.scopes.append(node.name)
        self.functions += is_function
        self.generic_visit(node)
        self.functions -= is_function
        self.scopes.pop()

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        self._scoped(node, True)

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_ClassDef(self, node: ast.ClassDef) -> None:
        self._scoped(node, False)

    def visit_If(self, node: ast.If) -> None:
        test = node.test
        name = test.id if isinstance(test, ast.Name) else test.attr if isinstance(test, ast.Attribute) else ""
        if name != "TYPE_CHECKING":
            return self.generic_visit(node)
        self.type_checking += 1
        for child in node.body:
            self.visit(child)
        self.type_checking -= 1
        for child in node.orelse:
            self.visit(child)

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            if alias.name.split(".")[0] == self.root:
                self._add(node, alias.name, ())

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            base = self.package.split(".")
            base = base[:len(base) - node.level + 1]
            origin = ".".join(base + ([node.module] if node.module else []))
        else:
            origin = node.module or ""
        if origin.split(".")[0] != self.root:
            return
        names = tuple(a.name for a in node.names if f"{origin}.{a.name}" not in self.known)
        if names:
            self._add(node, origin, names)
        for alias in node.names:
            if f"{origin}.{alias.name}" in self.known:
                self._add(node, f"{origin}.{alias.name}", ())

    def visit_Call(self, node: ast.Call) -> None:
        for arg in node.args:
            named = isinstance(arg, ast.Constant) and isinstance(arg.value, str) and arg.value in self.known
            if named and arg.value != self.root:  # the root package is imported by every module anyway
                self._add(node, arg.value, (), "by-name")
        self.generic_visit(node)


def imports(package: Path = PACKAGE) -> list[Import]:
    """Every import of a module of the package by a module of the package."""
    known = modules(package)
    out = []
    for name, path in known.items():
        reader = _Reader(name, path, known, path.relative_to(package.parent).as_posix())
        reader.visit(ast.parse(path.read_text(encoding="utf-8"), filename=str(path)))
        out += [i for i in reader.found if i.target in known]
    return out


def floor_of(floors=FLOORS) -> dict[str, int]:
    """{room: floor index}, 0 at the bottom."""
    return {r.rstrip("/"): i for i, (_, rooms) in enumerate(floors) for r in rooms}


def labels(floors=FLOORS) -> dict[str, str]:
    """{room: its name in listings and the picture}: `sweep/`, `problem.py`, `birod_ocp/__init__`."""
    out = {r.rstrip("/"): r if r.endswith("/") else f"{r}.py" for _, rooms in floors for r in rooms}
    return out | {"__init__": "birod_ocp/__init__"}


def room_edges(found: list[Import]) -> dict[tuple[str, str], Counter]:
    """{(from room, to room): Counter of import kinds}, between different rooms."""
    edges: dict[tuple[str, str], Counter] = defaultdict(Counter)
    for i in found:
        a, b = room(i.source), room(i.target)
        if a != b:
            edges[a, b][i.kind] += 1
    return dict(edges)


def _components(nodes, edges) -> list[list[str]]:
    """Strongly connected components with more than one room (Tarjan)."""
    succ = defaultdict(list)
    for a, b in edges:
        succ[a].append(b)
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in succ[v]:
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
                out.append(sorted(comp))

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return out


def _cycle_path(comp: list[str], edges) -> list[str]:
    """One cycle through the component's first room (breadth-first inside the component)."""
    start, members = comp[0], set(comp)
    prev, queue = {start: None}, [start]
    while queue:
        v = queue.pop(0)
        for a, b in sorted(edges):
            if a == v and b in members:
                if b == start:
                    path = [v]
                    while prev[path[-1]] is not None:
                        path.append(prev[path[-1]])
                    return [start, *reversed(path[:-1]), start]
                if b not in prev:
                    prev[b] = v
                    queue.append(b)
    return comp


def _where(i: Import) -> str:
    what = f"from {i.target} import {', '.join(i.names)}" if i.names else f"import {i.target}"
    what = f'"{i.target}" named in a call' if i.kind == "by-name" else what
    scope = "" if i.scope == "<module>" else f" in {i.scope}()"
    return f"{i.path}:{i.line}{scope}: {what} [{i.kind}]"


def check(package: Path = PACKAGE, floors=FLOORS) -> list[Violation]:
    """The violations of the rules in the module docstring, in a stable order."""
    found, level = imports(package), floor_of(floors)
    names = [f for f, _ in floors]
    out = []
    for mod, path in modules(package).items():
        r = room(mod)
        if r not in level:
            out.append(Violation("undeclared", f"undeclared room: {r}",
                                 f"{path.relative_to(package.parent).as_posix()} is in room {r!r}, which is on no "
                                 f"floor: declare it in FLOORS (tools/layers.py)"))
    for i in found:
        a, b = room(i.source), room(i.target)
        if a in level and b in level and level[b] > level[a]:
            out.append(Violation("upward", f"upward: {i.source} -> {i.target} ({i.kind})",
                                 f"{a} (floor {level[a] + 1}, {names[level[a]]}) imports {b} (floor {level[b] + 1}, "
                                 f"{names[level[b]]}): {_where(i)}"))
    edges = room_edges(found)
    for comp in _components({r for e in edges for r in e}, edges):
        path = _cycle_path(comp, edges)
        steps = []
        for a, b in zip(path, path[1:]):
            first = next(i for i in found if room(i.source) == a and room(i.target) == b)
            steps.append(f"{a} -> {b} ({_where(first)})")
        out.append(Violation("cycle", f"cycle: {' '.join(comp)}",
                             f"rooms {', '.join(comp)} import each other: " + "; ".join(steps)))
    problem = f"{package.name}.problem"
    for i in found:
        binds = "Problem" in i.names or (i.target == problem and not i.names)
        if binds and i.kind == "function" and i.source != package.name:
            out.append(Violation("deferred", f"function-level Problem import: {i.path} in {i.scope}",
                                 f"Problem imported inside a function: {_where(i)}"))
    return sorted(set(out), key=lambda v: (v.rule, v.key, v.text))


def _sizes(package: Path) -> dict[str, tuple[int, int]]:
    """{room: (modules, lines)}."""
    out: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for mod, path in modules(package).items():
        out[room(mod)][0] += 1
        out[room(mod)][1] += len(path.read_text(encoding="utf-8").splitlines())
    return {r: (m, n) for r, (m, n) in out.items()}


def listing(package: Path = PACKAGE, floors=FLOORS) -> str:
    """The floors top down, each room with its size and the rooms it imports (import statements
    per kind), then the violations."""
    edges, sizes, label = room_edges(imports(package)), _sizes(package), labels(floors)
    lines = []
    for n in range(len(floors) - 1, -1, -1):
        name, rooms = floors[n]
        lines.append(f"floor {n + 1}: {name}")
        for r in (key.rstrip("/") for key in rooms):
            if r not in sizes:
                lines.append(f"  {label[r]:<22} (not present)")
                continue
            m, k = sizes[r]
            lines.append(f"  {label[r]:<22} {m:>2} modules {k:>5} lines")
            for (a, b), kinds in sorted(edges.items()):
                if a == r:
                    counts = ", ".join(f"{kinds[x]} {x}" for x in KINDS if kinds[x])
                    lines.append(f"      -> {b:<14} {counts}")
    found = check(package, floors)
    lines.append(f"\n{len(found)} violation(s)" + (":" if found else ""))
    lines += [f"  [{v.rule}] {v.text}" for v in found]
    return "\n".join(lines)


def markdown(floors=FLOORS) -> str:
    """The floor table of docs/architecture.md (from FLOORS alone: it changes when the
    declaration does)."""
    rows = ["| floor | room | holds |", "|---|---|---|"]
    for n in range(len(floors) - 1, -1, -1):
        name, rooms = floors[n]
        for j, (r, what) in enumerate(rooms.items()):
            floor = f"{n + 1} {name}" if j == 0 else ""
            rows.append(f"| {floor} | `{labels(floors)[r.rstrip('/')]}` | {what} |")
    return "\n".join(rows)


def draw(path: Path, package: Path = PACKAGE, floors=FLOORS) -> None:
    """The floors as bands (bottom floor at the bottom), rooms as boxes, an arrow per pair of
    rooms labelled with its import statements; solid: some at module level, dashed: only inside
    functions or by name, dotted: only for type checkers; red: an arrow running up."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, Rectangle

    edges, sizes, level, label = room_edges(imports(package)), _sizes(package), floor_of(floors), labels(floors)
    width, band, box_h = 20.0, 1.0, 0.46
    fig, ax = plt.subplots(figsize=(16, 13))
    box = {}
    for n, (name, rooms) in enumerate(floors):
        ax.add_patch(Rectangle((-1.8, n * band + 0.05), width + 1.8, band - 0.1, color="0.93" if n % 2 else "0.97",
                               zorder=0))
        ax.text(-1.7, n * band + band / 2, f"{n + 1} {name}", va="center", fontsize=8, color="0.35")
        w = min(3.2, width / len(rooms) - 0.25)
        for j, r in enumerate(key.rstrip("/") for key in rooms):
            x = width * (j + 0.5) / len(rooms)
            x += width * 0.15 * ((n % 3) - 1) if len(rooms) == 1 else 0  # lone rooms staggered: fewer arrows
            #                                                             run through the boxes above and below
            y = n * band + band / 2
            box[r] = (x, y, w)
            present = r in sizes
            ax.add_patch(Rectangle((x - w / 2, y - box_h / 2), w, box_h, facecolor="white" if present else "0.9",
                                   edgecolor="0.2" if present else "0.6", linestyle="-" if present else ":",
                                   zorder=2))
            sub = f"{sizes[r][0]} mod, {sizes[r][1]} lines" if present else "not present"
            ax.text(x, y + 0.06, label[r], ha="center", va="center", fontsize=7.5, zorder=3)
            ax.text(x, y - 0.12, sub, ha="center", va="center", fontsize=5.5, color="0.4", zorder=3)

    def anchors(side: str) -> dict[tuple[str, str], float]:
        """x of each arrow's end on a box's bottom (outgoing down) or top (incoming from above),
        spread along the edge in the order of the other ends' x, so arrows fan out."""
        ends = defaultdict(list)
        for a, b in edges:
            own, other = (a, b) if side == "out" else (b, a)
            if own in box and other in box:
                ends[own].append(((box[other][0], box[other][1]), (a, b)))
        out = {}
        for own, lst in ends.items():
            lst.sort()
            x, _, w = box[own]
            for k, (_, e) in enumerate(lst):
                out[e] = x - 0.45 * w + 0.9 * w * (k + 0.5) / len(lst)
        return out

    start, end = anchors("out"), anchors("in")
    ax.set_xlim(-1.9, width + 0.1)
    ax.set_ylim(-0.1, len(floors) * band + 0.1)
    origin, ux, uy = ax.transData.transform([(0, 0), (1, 0), (0, 1)])
    k = (uy - origin)[1] / (ux - origin)[0]  # display aspect: arc3 bends arrows in display space
    for (a, b), kinds in sorted(edges.items()):
        if a not in box or b not in box:
            continue
        up, same = level[b] > level[a], level[b] == level[a]
        (xa, ya, _), (xb, yb, _) = box[a], box[b]
        sign = 1 if up else -1
        pa = (start[a, b], ya + sign * box_h / 2) if not same else (xa, ya + box_h / 2)
        pb = (end[a, b], yb - sign * box_h / 2) if not same else (xb, yb + box_h / 2)
        rad = 0.25 if up or same else 0.0
        style = "-" if kinds["module"] else ":" if kinds["type-checking"] == sum(kinds.values()) else "--"
        color = "red" if up else "0.35"
        ax.add_patch(FancyArrowPatch(pa, pb, arrowstyle="-|>", mutation_scale=7, color=color, linestyle=style,
                                     linewidth=1.4 if up else 0.6, alpha=0.9 if up else 0.45, zorder=4 if up else 1,
                                     connectionstyle=f"arc3,rad={rad}"))
        dx, dy = pb[0] - pa[0], pb[1] - pa[1]
        if rad:  # the count at the curve's middle (arc3: a quadratic Bezier)
            lx, ly = pa[0] + dx / 2 + rad * k * dy / 2, pa[1] + dy / 2 - rad * dx / (2 * k)
        else:  # the count just past the arrow's tail
            t = min(0.5, 0.14 / max(abs(dy), 1e-9))
            lx, ly = pa[0] + t * dx, pa[1] + t * dy
        ax.text(lx, ly, str(sum(kinds.values())), fontsize=5, ha="center", va="center", color=color, zorder=5,
                bbox=dict(boxstyle="round,pad=0.1", facecolor="white", edgecolor="none", alpha=0.8))
    ax.axis("off")
    ax.set_title("birod_ocp: floors (bottom to top) and rooms; arrows: imports between rooms, labelled with "
                 "their import statements\nsolid: module level; dashed: only inside functions or by name; "
                 "dotted: only for type checkers; red: runs up a floor (a violation)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 and list the violations, if any")
    ap.add_argument("--markdown", action="store_true", help="print the floor table of docs/architecture.md")
    ap.add_argument("--draw", metavar="PNG", type=Path, help="draw the floors, rooms and imports to PNG")
    args = ap.parse_args(argv)
    if args.markdown:
        print(markdown())
    if args.draw:
        draw(args.draw)
    if args.check:
        found = check()
        for v in found:
            print(f"[{v.rule}] {v.text}")
        print(f"{len(found)} violation(s) of the floors in tools/layers.py")
        return 1 if found else 0
    if not (args.markdown or args.draw):
        print(listing())
    return 0


if __name__ == "__main__":
    sys.exit(main())
