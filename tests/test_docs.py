"""The README's and the docs' examples run as written: every ``python`` block executes, every
``toml`` block parses, every ``qpik`` command of a ``bash`` block parses and passes the checks the
command makes before it runs, and every ``python benchmarks/...`` command names a script and
options it has. The README opens with the set-up commands CI runs, and its table is the one the
benchmark wrote."""

from __future__ import annotations

import re
import shlex
import tomllib
from pathlib import Path
from typing import NamedTuple

import pytest

import qpik
from qpik.experiments.cli import check_before_running, parser
from qpik.experiments.reach import plan_map
from qpik.experiments.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
GENERATED = DOCS / "_generated"
PAGES = [README, *sorted(DOCS.glob("*.md")), *sorted(GENERATED.glob("*.md"))]
FENCE = re.compile(r"^```(\w+)([^\n`]*)\n(.*?)^```$", flags=re.MULTILINE | re.DOTALL)
SET_UP = {"python3", "pip", ".", "pytest", "sphinx-build"}
"""Programs a bash block may run beside qpik and the benchmarks: the set-up and test commands."""


class Block(NamedTuple):
    page: Path
    line: int
    language: str
    options: str
    text: str


def blocks(language: str, pages: list[Path] = PAGES) -> list[Block]:
    """The fenced blocks of ``language`` in ``pages``, in order."""
    found = []
    for page in pages:
        text = page.read_text()
        for match in FENCE.finditer(text):
            if match.group(1) == language:
                line = text.count("\n", 0, match.start()) + 1
                found.append(Block(page, line, language, match.group(2).strip(), match.group(3)))
    return found


def name(block: Block) -> str:
    return f"{block.page.relative_to(ROOT)}:{block.line}"


def test_every_page_has_its_examples() -> None:
    assert len(PAGES) > 20 and all(page.is_file() for page in PAGES)
    assert len(blocks("python")) >= 12 and len(blocks("bash")) >= 10


PYTHON_PAGES = sorted({block.page for block in blocks("python")})


@pytest.mark.parametrize("page", PYTHON_PAGES, ids=lambda page: str(page.relative_to(ROOT)))
def test_python_blocks_run(page: Path) -> None:
    """A page's blocks run in order in one namespace, so a guide may build an example up."""
    namespace: dict[str, object] = {}
    for block in blocks("python", [page]):
        code = compile(block.text, name(block), "exec")
        if block.options != "notest":
            assert not block.options, f"{name(block)}: unknown option {block.options!r}"
            exec(code, namespace)


NOTEST = [block for block in blocks("python") if block.options == "notest"]


@pytest.mark.parametrize("block", NOTEST, ids=name)
def test_blocks_marked_notest_compile_and_say_why(block: Block) -> None:
    first = block.text.splitlines()[0]
    assert first.startswith("# notest: "), f"{name(block)}: the first line must give the reason"
    compile(block.text, name(block), "exec")
    pytest.skip(f"{name(block)} is only compiled: {first.removeprefix('# notest: ')}")


@pytest.mark.parametrize("block", blocks("toml"), ids=name)
def test_toml_blocks_parse(block: Block) -> None:
    tomllib.loads(block.text)


def commands(block: Block) -> list[list[str]]:
    """Each command of a bash block, as words, its environment assignments left out."""
    found = []
    for line in block.text.replace("\\\n", " ").splitlines():
        for command in line.split("&&"):
            words = shlex.split(command, comments=True)
            while words and re.fullmatch(r"[A-Z_]+=\S*", words[0]):
                words.pop(0)
            if words:
                found.append(words)
    return found


@pytest.mark.parametrize("block", blocks("bash"), ids=name)
def test_bash_commands_parse(block: Block, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the commands are shown run from the repository root
    for words in commands(block):
        if words[0] == "qpik":
            check_qpik_command(words[1:])
        elif words[0] == "python" and words[1:2] and words[1].startswith("benchmarks/"):
            check_benchmark_command(words[1:])
        else:
            assert words[0] in SET_UP, f"{name(block)}: an unchecked command: {shlex.join(words)}"


def check_qpik_command(arguments: list[str]) -> None:
    """What ``qpik`` checks before it runs: its arguments, the scenario, the rows, the paths."""
    try:
        args = parser().parse_args(arguments)
    except SystemExit as exit:  # --help, --version
        assert exit.code == 0, f"qpik {shlex.join(arguments)}: refused"
        return
    if args.command == "list":
        return
    if args.command == "reach":
        plan_map(args.robot, args.frame, grid=args.grid, orientations=args.orientations)
        return
    scenario = load_scenario(args.scenario)
    if args.command == "view":
        return  # its check is for a display
    labels = args.methods.split(",") if args.command == "compare" else []
    try:
        check_before_running(scenario, labels, args)
    except qpik.RenderingUnavailable:
        pass  # the command is right; this machine has no offscreen OpenGL


def check_benchmark_command(arguments: list[str]) -> None:
    script = ROOT / arguments[0]
    if not (ROOT / "benchmarks").is_dir():
        pytest.skip("benchmarks/ is not here (the sdist leaves it out)")
    assert script.is_file(), f"no benchmark {arguments[0]}"
    source = script.read_text()
    for option in (argument.split("=")[0] for argument in arguments[1:]):
        if option == "--out":
            assert "add_out_option(parser)" in source, f"{arguments[0]} has no --out"
        elif option.startswith("--"):
            assert f'"{option}"' in source, f"{arguments[0]} has no {option}"


def test_generated_benchmark_tables_name_their_command() -> None:
    """Each table the benchmarks wrote starts with the command that wrote it."""
    for page in GENERATED.glob("*.md"):
        if page.name.startswith("compare_"):
            continue
        first = page.read_text().splitlines()[0]
        command = re.match(r"`(python benchmarks/\w+\.py)`: ", first)
        assert command, f"{page.name}: {first!r}"
        assert command.group(1) == f"python benchmarks/{page.stem}.py"


def test_readme_opens_with_the_two_set_up_commands() -> None:
    first, second, *_ = (block.text.strip() for block in blocks("bash", [README]))
    assert first.endswith("qpik run tasks/panda_reach.toml")
    assert 'pip install -e ".[dev]"' in first
    assert second.endswith("pytest")


@pytest.mark.skipif(
    not (ROOT / ".ci").is_dir(), reason=".ci/ is not here (the sdist leaves it out)"
)
def test_ci_runs_the_readme_commands_and_builds_the_docs() -> None:
    ci = (ROOT / ".ci" / "run").read_text()
    assert "qpik run tasks/panda_reach.toml" in ci and "pytest" in ci
    assert "sphinx-build -W --keep-going" in ci and " docs " in ci


def test_readme_is_short_and_its_table_is_the_benchmarks() -> None:
    readme = README.read_text()
    assert len(readme.splitlines()) <= 250
    assert (GENERATED / "step_speed.md").read_text() in readme


def test_readme_and_docs_links_point_at_pages() -> None:
    for page in PAGES:
        for target in re.findall(r"\]\(((?!https?:)[^)#]+)(?:#[^)]*)?\)", page.read_text()):
            assert (page.parent / target).exists(), f"{page.relative_to(ROOT)}: no {target}"
