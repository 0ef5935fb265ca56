"""The docstring rule Ruff cannot express: complete Google sections where they are required.

Ruff (pyproject.toml) checks the style everywhere, and that the sections a docstring has are
true: ``Args:`` names every parameter (D417) and no other (DOC102), no ``Returns:`` / ``Yields:``
where nothing is returned / yielded (DOC202, DOC403). It has no rule that an ``Args:`` section must
exist, and its rules that ``Returns:`` / ``Yields:`` must (DOC201, DOC402) cannot be limited to
the code that needs them (they would demand restating sections of private helpers). This test
requires them:

- in the graded GP2 packages' code (``group_gp2``, ``group_gp2_interfaces`` as shipped in the
  submission zip, outside their ``test/`` folders) every function and method, private and nested
  ones too, documents each parameter under ``Args:``, a returned value under ``Returns:`` and a
  generator under ``Yields:``;
- elsewhere the same holds for the public API: module-level functions, and methods of public
  classes, whose names do not start with ``_`` (``__init__`` counts, its arguments documented in
  its own docstring or the class's), in the packages, ``scripts/``, ``benchmarks/`` and launch
  files. Tests (every ``test/`` / ``tests/`` folder, the graded packages' included, with their
  helpers), conftest files and private helpers may have a one-line docstring.
"""

import ast
import re
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
GRADED = ("group_gp2", "group_gp2_interfaces")
PUBLIC_API = ("sim_drake", "fleet", "devkit", "scripts", "benchmarks")
SKIPPED_PARTS = {"build", "install", "log", ".venv", "vendor", "__pycache__"}
SECTION = re.compile(
    r"^(\s*)(Args|Arguments|Returns|Yields|Raises|Attributes|Examples?|Notes?):\s*$"
)
ALIASES = {"Arguments": "Args"}
ENTRY = re.compile(r"^\s*(\*{0,2}\w+)\s*(\([^)]*\))?\s*:")

Function = ast.FunctionDef | ast.AsyncFunctionDef


def _sections(doc: str) -> dict[str, list[str]]:
    """Google sections of a docstring: name -> the entry names (Args) or lines below it."""
    sections: dict[str, list[str]] = {}
    current: list[str] | None = None
    indent = 0
    for line in doc.expandtabs().splitlines():
        match = SECTION.match(line)
        if match:
            indent = len(match.group(1))
            current = sections.setdefault(ALIASES.get(match.group(2), match.group(2)), [])
            continue
        if current is None or not line.strip():
            continue
        if len(line) - len(line.lstrip()) <= indent:
            current = None
            continue
        current.append(line)
    return sections


def _documented_args(doc: str | None) -> set[str] | None:
    """Names under ``Args:`` (None when the docstring has no such section)."""
    lines = _sections(doc or "").get("Args")
    if lines is None:
        return None
    entry_indent = min(len(x) - len(x.lstrip()) for x in lines) if lines else 0
    names = set()
    for line in lines:
        match = ENTRY.match(line)
        if match and len(line) - len(line.lstrip()) == entry_indent:
            names.add(match.group(1).lstrip("*"))
    return names


def _own_nodes(function: Function) -> Iterator[ast.AST]:
    """The nodes of a function's body, without those of nested functions, lambdas and classes."""
    stack: list[ast.AST] = list(function.body)
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if not isinstance(child, (*Function.__args__, ast.Lambda, ast.ClassDef)):
                stack.append(child)


def _parameters(function: Function, is_method: bool) -> list[str]:
    """Parameter names a docstring must document (``self`` / ``cls`` of a method excluded)."""
    args = function.args
    names = [a.arg for a in (*args.posonlyargs, *args.args)]
    static = any(getattr(d, "id", None) == "staticmethod" for d in function.decorator_list)
    if is_method and not static and names:
        names = names[1:]
    names += [args.vararg.arg] if args.vararg else []
    names += [a.arg for a in args.kwonlyargs]
    names += [args.kwarg.arg] if args.kwarg else []
    return names


def _problems(function: Function, is_method: bool, class_doc: str | None) -> list[str]:
    """What the docstring of ``function`` lacks under the complete-sections rule."""
    doc = ast.get_docstring(function)
    if doc is None:
        return ["no docstring"]
    problems = []
    decorators = {getattr(d, "id", getattr(d, "attr", None)) for d in function.decorator_list}
    if decorators & {"overload", "setter", "deleter"}:
        return []
    params = _parameters(function, is_method)
    if params:
        documented = _documented_args(doc)
        if documented is None and function.name == "__init__":
            documented = _documented_args(class_doc)
        if documented is None:
            problems.append(f"no Args section for {', '.join(params)}")
        elif missing := [p for p in params if p not in documented]:
            problems.append(f"Args lacks {', '.join(missing)}")
    own = list(_own_nodes(function))
    sections = _sections(doc)
    if any(isinstance(n, (ast.Yield, ast.YieldFrom)) for n in own):
        if "Yields" not in sections:
            problems.append("no Yields section")
    elif "property" not in decorators and any(
        isinstance(n, ast.Return)
        and n.value is not None
        and not (isinstance(n.value, ast.Constant) and n.value.value is None)
        for n in own
    ):
        if "Returns" not in sections:
            problems.append("no Returns section")
    return problems


def _offenders_in(tree: ast.Module, graded: bool) -> Iterator[tuple[int, str]]:
    """(line, message) of each function of a module that breaks the rule for its scope."""

    def visit(body: list[ast.stmt], public: bool, cls: ast.ClassDef | None) -> Iterator:
        """Walk one body; ``public`` tells whether every enclosing scope is public API."""
        for node in body:
            if isinstance(node, ast.ClassDef):
                yield from visit(node.body, public and not node.name.startswith("_"), node)
            elif isinstance(node, Function):
                name = node.name
                required = graded or (public and (not name.startswith("_") or name == "__init__"))
                if required:
                    class_doc = ast.get_docstring(cls) if cls is not None else None
                    for problem in _problems(node, cls is not None, class_doc):
                        yield node.lineno, f"{name}: {problem}"
                # Nested functions are public API nowhere; graded code documents them too.
                if graded:
                    yield from visit(node.body, public, None)

    yield from visit(tree.body, True, None)


def offenders(source: str, relative: str) -> list[str]:
    """``path:line: function: problem`` for each function of one file that breaks the rule."""
    parts = Path(relative).parts
    is_test_file = "test" in parts or "tests" in parts or parts[-1] == "conftest.py"
    graded = parts[0] in GRADED and not is_test_file
    if is_test_file or (not graded and parts[0] not in PUBLIC_API):
        return []
    tree = ast.parse(source, filename=relative)
    return [f"{relative}:{line}: {msg}" for line, msg in _offenders_in(tree, graded)]


def _repository_files() -> Iterator[Path]:
    """The Python files of the repository that the rule covers."""
    for top in (*GRADED, *PUBLIC_API):
        for path in sorted((REPO / top).rglob("*.py")):
            if not SKIPPED_PARTS & set(path.relative_to(REPO).parts):
                yield path


def test_graded_code_and_public_api_document_every_argument_and_result() -> None:
    """Every function the rule covers has complete Args / Returns / Yields; offenders by line."""
    found = [
        problem
        for path in _repository_files()
        for problem in offenders(path.read_text(encoding="utf-8"), str(path.relative_to(REPO)))
    ]
    assert not found, "docstrings without the required Google sections:\n" + "\n".join(found)


def test_the_rule_reports_each_missing_section_with_its_line() -> None:
    """A graded private helper, a public fleet function: each missing section is named."""
    source = '''"""M."""


def _helper(a: int, b: int) -> int:
    """One line."""
    return a + b


def _documented(a: int) -> int:
    """Doubles.

    Args:
        a: Any.

    Returns:
        Twice ``a``.
    """
    return 2 * a


def gen(n: int):
    """Counts.

    Args:
        n: Bound.
    """
    yield from range(n)
'''
    assert offenders(source, "group_gp2/group_gp2/x.py") == [
        "group_gp2/group_gp2/x.py:4: _helper: no Args section for a, b",
        "group_gp2/group_gp2/x.py:4: _helper: no Returns section",
        "group_gp2/group_gp2/x.py:21: gen: no Yields section",
    ]
    # Outside the graded packages a private helper may be one line; public API may not.
    assert offenders(source, "fleet/fleet/x.py") == ["fleet/fleet/x.py:21: gen: no Yields section"]
    # Tests and their helpers may be one line everywhere, the graded packages' test folders too.
    test_source = source.replace("def gen", "def test_gen")
    assert offenders(test_source, "fleet/test/test_x.py") == []
    assert offenders(source, "group_gp2/test/gp2_x.py") == []
    # __init__ may document its arguments in the class docstring; a partial Args is named.
    cls = '''class A:
    """A.

    Args:
        a: Any.
    """

    def __init__(self, a: int) -> None:
        """Make."""

    def run(self, a: int, *rest: int, flag: bool = False) -> None:
        """Run.

        Args:
            a: Any.
        """
'''
    assert offenders(cls, "sim_drake/sim_drake/x.py") == [
        "sim_drake/sim_drake/x.py:11: run: Args lacks rest, flag"
    ]
