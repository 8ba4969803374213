"""The README's promises: CI runs its test command, and its Python snippet runs."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()


def quick_start_commands() -> list[str]:
    block = re.search(r"## Quick start.*?```bash\n(.*?)```", README, re.S).group(1)
    return [line for line in block.splitlines() if line and not line.startswith("#")]


def test_quick_start_has_a_run_command_and_a_test_command():
    run, test = quick_start_commands()
    assert "examples/ddpg_halfcheetah.py" in run
    assert test.endswith("-m pytest")


def test_ci_runs_the_readme_test_command():
    _, test = quick_start_commands()
    assert test in (ROOT / ".ci" / "run").read_text().splitlines()


def test_python_snippets_run():
    for snippet in re.findall(r"```python\n(.*?)```", README, re.S):
        namespace: dict = {}
        exec(compile(snippet, "README.md", "exec"), namespace)
        assert namespace["batch"].shape == (256,)


def test_the_wheel_install_line_finds_its_constraints_outside_a_clone():
    # from an empty directory holding only dist/ (issue 29): the build puts constraints.txt there
    block = re.search(r"\*\*As a wheel.*?```bash\n(.*?)```", README, re.S).group(1)
    build, install = block.splitlines()[:2]
    assert "cp constraints.txt dist/" in build and "-c dist/constraints.txt" in install
