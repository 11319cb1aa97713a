"""Every third-party package the toolkit imports is declared in pyproject.toml, not
left to arrive through another package's requirements; the examples' in an extra."""

import ast
import re
import sys
import tomllib
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Parts of torch that need packages torch does not require.
NEEDS = {"torch.utils.tensorboard": ("tensorboard",), "torch.onnx.": ("onnx", "onnxscript")}


def declared() -> tuple[set[str], set[str]]:
    """(distributions of [project] dependencies, those of every extra), normalised."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    name = lambda req: re.split(r"[<>=!~\[; ]", req, maxsplit=1)[0].lower().replace("_", "-")  # noqa: E731
    extras = {name(r) for reqs in project["optional-dependencies"].values() for r in reqs}
    return {name(r) for r in project["dependencies"]}, extras


def needed(files) -> dict[str, set[str]]:
    """Distribution -> files that import one of its modules (or use a part of torch that needs it)."""
    owners = metadata.packages_distributions()
    out: dict[str, set[str]] = {}
    for path in files:
        text = path.read_text()
        modules = set()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Import):
                modules |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                modules.add(node.module.split(".")[0])
        for module in modules - set(sys.stdlib_module_names) - {"toolkit", "cli", "tests", "__future__"}:
            for dist in owners.get(module, [module]):
                out.setdefault(dist.lower().replace("_", "-"), set()).add(path.name)
        for part, dists in NEEDS.items():
            if part in text:
                for dist in dists:
                    out.setdefault(dist, set()).add(path.name)
    return out


def test_what_the_toolkit_imports_is_declared():
    deps, _ = declared()
    used = needed([ROOT / "cli.py", *sorted((ROOT / "toolkit").rglob("*.py"))])
    assert {"tensorboard", "onnx", "onnxscript", "torch", "gymnasium"} <= set(used)
    missing = {d: sorted(f)[:3] for d, f in used.items() if d not in deps}
    assert not missing, f"imported but not in [project] dependencies: {missing}"


def test_what_the_examples_import_is_declared_in_an_extra():
    deps, extras = declared()
    used = needed(sorted((ROOT / "examples").glob("*.py")))
    missing = {d: sorted(f) for d, f in used.items() if d not in deps | extras}
    assert not missing, f"the examples import packages no extra declares: {missing}"
