"""The README and the user's guide (docs/*.md) say what is true: every
relative link and #anchor resolves, every ```yaml block is a scenario that
loads (and is built, here or by the test named for its page), every
`pa10drake`, `make` and `benchmarks/*.py` command line of a ```sh block
names a subcommand, target, script and options that exist, every ```python
block runs, and the README stays a front page (at most 250 lines)."""

import functools
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PAGES = [REPO / "README.md"] + sorted((REPO / "docs").glob("*.md"))
FENCE = re.compile(r"^```([A-Za-z0-9_+-]*)\n(.*?)^```[ \t]*$", re.M | re.S)

# Pages whose ```yaml blocks another test builds, and that test's file.
BUILT_ELSEWHERE = {
    "docs/scenarios.md": "tests/test_rmrc.py",
    "docs/force.md": "tests/test_force.py",
}


def rel(page):
    return page.relative_to(REPO).as_posix()


def blocks(page, lang):
    return [body for kind, body in FENCE.findall(page.read_text())
            if kind == lang]


def all_blocks(lang):
    return [(rel(page), body) for page in PAGES for body in blocks(page, lang)]


# ---------------------------------------------------------------- links

def slug(heading):
    """GitHub's anchor for a heading: lowercase, punctuation dropped (all
    but '-' and '_'; backticks and parentheses too), spaces to '-'."""
    text = heading.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page):
    text = FENCE.sub("", page.read_text())
    seen, result = {}, set()
    for heading in re.findall(r"^#{1,6}[ \t]+(.+?)[ \t#]*$", text, re.M):
        base = slug(heading)
        n = seen.get(base, 0)
        seen[base] = n + 1
        result.add(base if n == 0 else f"{base}-{n}")
    return result


def links(page):
    """The targets of [text](target) and ![alt](target) outside code."""
    text = FENCE.sub("", page.read_text())
    text = re.sub(r"`[^`\n]*`", "", text)
    return re.findall(r"\]\(([^)\s]+)\)", text)


def test_the_slug_follows_githubs_rules():
    assert slug("The real arm (`pa10drake hw`, `pa10drake driver`)") == \
        "the-real-arm-pa10drake-hw-pa10drake-driver"
    assert slug("Scenarios (`diagrams/*.yaml`)") == "scenarios-diagramsyaml"
    assert slug("Path quality beside Drake's differential IK") == \
        "path-quality-beside-drakes-differential-ik"
    assert slug("What happens when…") == "what-happens-when"
    assert slug("The stable ABI's cost") == "the-stable-abis-cost"


def test_every_relative_link_and_anchor_resolves():
    checked, broken = 0, []
    for page in PAGES:
        for target in links(page):
            if re.match(r"[a-z]+:", target):  # https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            checked += 1
            if not dest.exists():
                broken.append(f"{rel(page)}: {target}: no such file")
            elif anchor and anchor not in anchors(dest):
                broken.append(f"{rel(page)}: {target}: no heading "
                              f"#{anchor} in {dest.relative_to(REPO)}")
    assert not broken, "\n".join(broken)
    assert checked >= 40, checked


def test_the_readme_links_every_page_of_the_guide():
    linked = {(REPO / target.partition("#")[0]).resolve()
              for target in links(REPO / "README.md")}
    missing = [rel(page) for page in PAGES[1:] if page not in linked]
    assert not missing, missing


def test_the_pictures_are_shown():
    shown = {(page.parent / t).resolve() for page in PAGES
             for t in links(page) if t.endswith(".png")}
    pictures = set((REPO / "docs").glob("*.png"))
    assert pictures <= shown, sorted(p.name for p in pictures - shown)
    assert "docs/meshcat.png" in links(REPO / "README.md")


# ---------------------------------------------------------------- yaml

def test_every_yaml_block_is_a_scenario_that_loads_and_is_built():
    from pydrake.geometry import Meshcat
    from pydrake.lcm import DrakeLcm
    from pa10drake.scenario import LoadScenario
    from pa10drake.station import MakeRmrcDiagram
    found = all_blocks("yaml")
    assert len(found) >= 15, len(found)
    for page, test in BUILT_ELSEWHERE.items():
        assert page.split("/")[-1] in (REPO / test).read_text(), (page, test)
        assert blocks(REPO / page, "yaml"), page
    meshcat = Meshcat()
    built = 0
    for page, block in found:
        scenario = LoadScenario(data=block)   # every block is a scenario
        if page in BUILT_ELSEWHERE:
            continue
        diagram = MakeRmrcDiagram(scenario, meshcat, lcm=DrakeLcm("memq://"))
        assert diagram.get_name() == "rmrc", (page, block)
        meshcat.DeleteAddedControls()
        built += 1
    assert built >= 1  # the collision guard's obstacles


# ---------------------------------------------------------------- sh

BIN = Path(sys.executable).parent


@functools.cache
def help_text(*command):
    result = subprocess.run(list(command) + ["--help"], cwd=REPO,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, (command, result.stderr)
    return result.stdout


def pa10drake_help(sub):
    return help_text(str(BIN / "pa10drake"), *([sub] if sub else []))


def make_targets():
    return set(re.findall(r"^([A-Za-z0-9_-]+):", (REPO / "Makefile")
                          .read_text(), re.M))


def options_of(help_output):
    return set(re.findall(r"(?<![\w-])(--?[A-Za-z][\w-]*)", help_output))


def check_options(words, help_output, where):
    known = options_of(help_output)
    return [f"{where}: {w.split('=')[0]} not in --help" for w in words
            if w.startswith("-") and w.split("=")[0] not in known]


def command_lines():
    for page, body in all_blocks("sh"):
        for line in body.splitlines():
            words = shlex.split(line, comments=True)
            if words and words[-1] == "&":
                words = words[:-1]
            if words:
                yield page, line.strip(), words


def test_every_command_line_names_what_exists():
    problems, counts = [], {"pa10drake": 0, "make": 0, "benchmarks": 0}
    subcommands = set(re.findall(r"^    ([a-z][\w-]+)", pa10drake_help(None),
                                 re.M))
    assert {"sim", "hw", "driver", "ft-sensor", "diagram", "info"} <= \
        subcommands
    for page, line, words in command_lines():
        where = f"{page}: {line}"
        program = words[0].split("/")[-1]
        if program == "pa10drake":
            counts["pa10drake"] += 1
            rest = words[1:]
            sub = rest[0] if rest and not rest[0].startswith("-") else None
            if sub is not None:
                rest = rest[1:]
                if sub not in subcommands:
                    problems.append(f"{where}: no subcommand {sub}")
                    continue
            problems += check_options(rest, pa10drake_help(sub), where)
            # The file after --teach is one the run writes.
            written = {b for a, b in zip(rest, rest[1:]) if a == "--teach"}
            problems += [f"{where}: no file {w}" for w in rest
                         if w.endswith(".yaml") and w not in written
                         and not (REPO / w).exists()]
        elif program == "make":
            counts["make"] += 1
            problems += [f"{where}: no make target {w}" for w in words[1:]
                         if "=" not in w and w not in make_targets()]
        elif len(words) > 1 and words[1].startswith("benchmarks/"):
            counts["benchmarks"] += 1
            script = REPO / words[1]
            if not script.exists():
                problems.append(f"{where}: no script {words[1]}")
                continue
            problems += check_options(
                words[2:], help_text(sys.executable, str(script)), where)
        else:
            problems.append(f"{where}: not a command this test knows")
    assert not problems, "\n".join(problems)
    assert counts["pa10drake"] >= 15 and counts["make"] >= 2 and \
        counts["benchmarks"] >= 5, counts


def test_the_option_check_refuses_an_unknown_option():
    assert check_options(["--duration", "10"], pa10drake_help("sim"), "x") \
        == []
    assert check_options(["--durations"], pa10drake_help("sim"), "x")


# ---------------------------------------------------------------- python

@pytest.mark.parametrize("page, block", all_blocks("python"))
def test_every_python_block_runs(page, block):
    result = subprocess.run([sys.executable, "-c", block], cwd=REPO,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, (page, result.stderr[-2000:])


# ---------------------------------------------------------------- README

def test_the_readme_is_a_front_page():
    lines = (REPO / "README.md").read_text().splitlines()
    assert len(lines) <= 250, len(lines)
