"""The layout shows the pipeline: each stage imports only the stages below it, and no module
imports another in a circle."""
import ast
import pathlib

import eulag

PACKAGE = pathlib.Path(eulag.__file__).parent
#: The stages from the bottom up (the order of eulag/__init__'s docstring).
STAGES = ["model", "equations", "shots", "search", "methods", "scenes", "data", "tools"]


def _imports(path):
    """The eulag modules a file imports (at its top or inside a function)."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("eulag"):
            yield node.module
            for alias in node.names:
                yield f"{node.module}.{alias.name}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("eulag"):
                    yield alias.name


def _stage(module):
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in STAGES else None


def test_every_module_lives_in_a_stage():
    loose = sorted(p.name for p in PACKAGE.glob("*.py"))
    # the public face: the package, `python -m eulag` and the three public scene modules' shims
    assert loose == ["__init__.py", "__main__.py", "branches.py", "couette.py", "experiment.py"]
    for sub in PACKAGE.iterdir():
        if sub.is_dir() and sub.name != "__pycache__":
            assert sub.name in STAGES, sub
            assert ast.get_docstring(ast.parse((sub / "__init__.py").read_text())), sub


def test_no_stage_imports_a_higher_one():
    bad = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).parts
        if len(rel) < 2:
            continue
        mine = STAGES.index(rel[0])
        for module in _imports(path):
            stage = _stage(module)
            if stage is not None and STAGES.index(stage) > mine:
                bad.append(f"{'/'.join(rel)} imports {module}")
    assert not bad, bad


def test_the_public_modules_are_the_scene_modules():
    import eulag.branches
    import eulag.couette
    import eulag.experiment
    from eulag.scenes import branches, couette, experiment
    assert eulag.branches is branches and eulag.couette is couette and eulag.experiment is experiment
    assert eulag.solve.__module__ == "eulag.methods.solvers"
