"""User-facing text speaks the user's language: the README, every command's --help, and the strings the package
shows (errors, printed lines, report and write-up text) cite the model by its authors and title, never the
project's internal names for the paper ("the seed", "seed 2.4.2") or its design brief ("SPEC 5.1"). The random
seed of `capable` and `population` (--seed) is the one use of the word."""

import argparse
import ast
import re

import pytest
from support import REPO

from shoulder_fmu.cli import build_parser

INTERNAL = re.compile(r"\bSPEC\b|(?i:\bthe seed\b|\bseed's\b|\bseed\s*(?:§|\d+\.\d|eqs?\.|fig))")


def subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def shown_strings(path):
    """(line, text) of every string constant in a module except docstrings (developer documentation)."""
    tree = ast.parse(path.read_text())
    docstrings = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    return [
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings
    ]


def test_the_pattern_finds_internal_citations_and_spares_the_random_seed():
    for internal in ("(seed 2.4.2)", "the seed's figure 2", "SPEC 5.1 columns", "seed §2.5", "The seed measured"):
        assert INTERNAL.search(internal), internal
    for fine in (
        "--seed 1",
        "random seed: the same seed gives the same workers",
        "seed 1; capable =",
        "specific tension",
        "Dickerson, Chaffin & Hughes (2007)",
    ):
        assert not INTERNAL.search(fine), fine


def test_readme_cites_the_paper_and_not_internal_names():
    readme = (REPO / "README.md").read_text()
    assert "Dickerson, Chaffin & Hughes" in readme
    assert "A mathematical musculoskeletal shoulder model for proactive ergonomic analysis" in readme
    found = [m.group(0) for m in INTERNAL.finditer(readme)]
    assert found == []


def test_readme_starts_with_the_two_commands():
    readme = (REPO / "README.md").read_text()
    block = readme.split("```sh\n", 1)[1].split("```", 1)[0]
    assert [line.split("#")[0].strip() for line in block.strip().splitlines()] == ["make example", "make test"]


def test_every_command_is_in_the_readme_and_every_option_has_help():
    readme = (REPO / "README.md").read_text()
    for name, parser in subcommands().items():
        assert f"shoulder-fmu {name}" in readme, name
        for action in parser._actions:
            if not isinstance(action, argparse._HelpAction):
                assert action.help, f"{name} {action.option_strings or action.dest}"


@pytest.mark.parametrize("name", list(subcommands()))
def test_help_is_in_the_users_words(name):
    text = subcommands()[name].format_help()
    assert INTERNAL.search(text) is None, INTERNAL.search(text).group(0)
    assert "%%" not in text  # argparse formats %% in option help only, not in titles and descriptions
    groups = re.findall(r"^(\S[^\n]*):\n", text, flags=re.M)
    assert len(groups) == len(set(groups)), groups  # e.g. one "model:" group
    assert INTERNAL.search(build_parser().format_help()) is None


def test_strings_the_package_shows_do_not_cite_internal_names():
    """Errors, printed lines, report text, figure titles and the studies' write-up are string constants of the
    package (docstrings aside, which are developer documentation)."""
    found = []
    for folder in ("shoulder_fmu", "adapters"):
        for path in sorted((REPO / folder).rglob("*.py")):
            found += [
                f"{path.relative_to(REPO)}:{line}: {text[:80]!r}"
                for line, text in shown_strings(path)
                if INTERNAL.search(text)
            ]
    assert found == []


def test_the_studies_write_up_cites_the_paper():
    """The write-up copies each study module's first docstring paragraph into findings.md."""
    from shoulder_fmu.studies import STUDIES

    for name, module in STUDIES.items():
        first = module.__doc__.split("\n\n")[0]
        assert INTERNAL.search(first) is None, (name, first)
        assert INTERNAL.search(module.TITLE) is None, (name, module.TITLE)
