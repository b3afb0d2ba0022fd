"""The README and the getting-started page as a newcomer runs them: every Python block executes, every shell block
is the set-up .ci/run performs or a sweep that Snakemake accepts (dry run), and the README stays a short page."""

import os
import re
import shutil
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGES = ["README.md", os.path.join("docs", "getting-started.md")]
SNAKEMAKE = shutil.which("snakemake", path=os.path.dirname(sys.executable)) or shutil.which("snakemake")


def blocks(page, lang):
    """The fenced code blocks of one language in a Markdown page, in order."""
    text = open(os.path.join(REPO, page), encoding="utf-8").read()
    return re.findall(rf"^```{lang}\n(.*?)^```", text, flags=re.S | re.M)


def commands(page):
    """The shell commands of a page's bash blocks, comments dropped, continuation lines joined."""
    out = []
    for b in blocks(page, "bash"):
        for line in b.replace("\\\n", " ").splitlines():
            line = line.split("#", 1)[0].strip()
            out += [c.strip() for c in line.split("&&") if c.strip()]
    return out


def test_the_readme_is_a_short_page():
    n = sum(1 for _ in open(os.path.join(REPO, "README.md"), encoding="utf-8"))
    assert n <= 200, f"README.md has {n} lines"


@pytest.mark.parametrize("page", PAGES)
def test_python_blocks_run(page, tmp_path):
    code = blocks(page, "python")
    assert code, f"{page} has no Python block"
    for i, src in enumerate(code):
        r = subprocess.run([sys.executable, "-c", src], cwd=REPO, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, f"{page}, Python block {i + 1}:\n{src}\n{r.stderr}"


@pytest.mark.parametrize("page", PAGES)
def test_set_up_and_test_commands_are_what_ci_runs(page):
    ci = open(os.path.join(REPO, ".ci", "run"), encoding="utf-8").read()
    cmds = commands(page)
    for c in cmds:
        if c.startswith(("python3 -m venv", ". .venv", "pip install", "python -m pytest")):
            assert c.replace(".venv", "") in ci.replace(".venv", ""), f"{page}: {c!r} is not what .ci/run does"
    assert "python -m pytest -q" in cmds and any(c.startswith("snakemake") for c in cmds)


@pytest.mark.slow
@pytest.mark.skipif(SNAKEMAKE is None, reason="snakemake not installed")
@pytest.mark.parametrize("page", PAGES)
def test_sweep_commands_are_accepted_by_snakemake(page, tmp_path):
    shutil.copytree(os.path.join(REPO, "config"), tmp_path / "config")
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    for c in commands(page):
        if not c.startswith("snakemake") or "--profile" in c:
            continue
        args = c.split()[1:]
        r = subprocess.run([SNAKEMAKE, "-s", os.path.join(REPO, "Snakefile"), "--directory", str(tmp_path), "-n",
                            *args], capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, f"{page}: {c}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
        assert "simulate" in r.stdout
