"""The docstrings' examples run, module by module, on the installed package.

(``pytest --doctest-modules`` would import the source folders a second time under names derived
from the checkout's directory, since the folders are mapped into ``anytime_learning`` by
``package-dir``; importing the package itself checks the same examples on the code users get.)
"""

import doctest
import importlib
import pkgutil
from pathlib import Path

import pytest

import anytime_learning

MODULES = sorted(m.name for m in pkgutil.walk_packages(anytime_learning.__path__, "anytime_learning."))


@pytest.mark.parametrize("name", [m for m in MODULES if not m.endswith("__main__")])
def test_doctests(name: str) -> None:
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS, verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"


def test_the_package_has_examples_to_run() -> None:
    finder = doctest.DocTestFinder()
    total = sum(len(t.examples) for m in MODULES if not m.endswith("__main__") for t in finder.find(importlib.import_module(m)))
    assert total >= 15, total


def test_the_readme_api_example_runs() -> None:
    """The README's Python API section is a doctest: its example runs and answers as it says."""
    text = (Path(anytime_learning.__file__).parent / "README.md").read_text()
    block = text.split("## Python API", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    test = doctest.DocTestParser().get_doctest(block, {}, "README: Python API", "README.md", 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert runner.failures == 0 and runner.tries >= 6, (runner.failures, runner.tries)
