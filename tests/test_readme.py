"""Every Python example in README.md and docs/*.md runs as written (so that none can rot), and every
relative link in them points at a file of the repository."""

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "models").glob("**/README.md"))]
EXAMPLES = [(page, code) for page in PAGES
            for code in re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S)]


def test_the_pages_have_their_examples():
    assert len(EXAMPLES) >= 4
    assert any(page.name == "README.md" for page, _ in EXAMPLES)


@pytest.mark.parametrize("page,code", EXAMPLES,
                         ids=[f"{page.relative_to(ROOT)}:{i + 1}" for i, (page, _) in enumerate(EXAMPLES)])
def test_example_runs(page, code):
    exec(compile(code, str(page.relative_to(ROOT)), "exec"), {"__name__": "readme_example"})


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_relative_links_resolve(page):
    """Markdown links and images ](target) that are not URLs name files that exist, relative to the page."""
    text = page.read_text(encoding="utf-8")
    targets = [t.split("#")[0] for t in re.findall(r"\]\(([^)\s]+)\)", text) if "://" not in t]
    missing = [t for t in targets if t and not (page.parent / t).exists()]
    assert not missing, f"{page.name} links to missing files: {missing}"


def test_readme_cites_nothing_outside_the_repository():
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for outside in ("../shared", "EVOLUTION-NOTES", "MUJOCO-NOTES", "paper.md", "the issue's"):
            assert outside not in text, f"{page.name} mentions {outside!r}"


def test_readme_fits_on_a_few_screens():
    assert len((ROOT / "README.md").read_text(encoding="utf-8").splitlines()) <= 400


def _command_lines():
    """Every kite-mj command line in the pages' indented blocks, split at && and without its comment."""
    import shlex

    for page in PAGES:
        for line in page.read_text(encoding="utf-8").splitlines():
            if not line.startswith("    "):
                continue
            for part in line.split("&&"):  # (an indented prose line of a nested list is no command)
                if part.strip().startswith(("kite-mj ", ".venv/bin/kite-mj ")):
                    yield page, shlex.split(part, comments=True)[1:]


def test_every_documented_command_line_parses():
    """Options renamed or removed show up here, not as a user's 'unrecognized arguments'."""
    from kite_mj.cli import parser

    lines = list(_command_lines())
    assert len(lines) >= 20
    for page, argv in lines:
        try:
            parser().parse_args(argv)
        except Exception as err:  # the CLI's own one-line usage error
            raise AssertionError(f"{page.name}: kite-mj {' '.join(argv)}: {err}") from None


def test_named_modules_files_and_attributes_exist():
    """`kite_mj.x.NAME` and `dir/file.ext` in the pages name what the repository holds (modules move)."""
    import importlib

    missing = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for dotted in set(re.findall(r"`(kite_mj(?:\.\w+)+)", text)):
            parts = dotted.split(".")
            for i in range(len(parts), 0, -1):
                try:
                    obj = importlib.import_module(".".join(parts[:i]))
                    break
                except ImportError:
                    continue
            try:
                for name in parts[i:]:
                    obj = getattr(obj, name)
            except AttributeError:
                missing.append(f"{page.name}: {dotted}")
        for path in set(re.findall(r"`((?:kite_mj|scripts|models|results|tests|docs)/[\w./-]+\.(?:py|md|json|toml|csv\.gz|"
                                   r"png|csv|sh|xml))", text)):
            if not (ROOT / path).exists():
                missing.append(f"{page.name}: {path}")
    assert not missing, missing
