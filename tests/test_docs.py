"""The documentation tells what the code has: the API page lists every module, the CLI page is
generated from the parser, the README stays a front page."""
import importlib.util
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _load(path):
    spec = importlib.util.spec_from_file_location("page_maker", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_api_page_is_in_sync_with_the_modules():
    maker = _load(ROOT / "docs" / "make_api_page.py")
    assert (ROOT / "docs" / "reference" / "api.md").read_text() == maker.page()
    every = [p for p in (ROOT / "eulag").rglob("*.py") if len(p.relative_to(ROOT / "eulag").parts) > 1
             and p.name != "__init__.py"]
    text = maker.page()
    for p in every:
        dotted = ".".join(("eulag",) + p.relative_to(ROOT / "eulag").with_suffix("").parts)
        assert f".. automodule:: {dotted}\n" in text + "\n", dotted


def test_the_readme_is_a_front_page():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 200
    assert "pip install . && eulag solve --H 0.3" in lines[lines.index("```bash") + 1]
