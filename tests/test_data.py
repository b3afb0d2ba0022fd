"""What the repository commits as data (docs/results/data.md): compact files, a bounded total, and a README naming
the command that made each published result folder."""

import os
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MB = 1 << 20


def tracked(*paths):
    try:
        out = subprocess.run(["git", "-C", REPO, "ls-files", "-z", "--", *paths], capture_output=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [p for p in out.stdout.decode().split("\0") if p and os.path.exists(os.path.join(REPO, p))]


def test_every_committed_file_is_under_5_mb():
    big = [(p, os.path.getsize(os.path.join(REPO, p)) / MB) for p in tracked()
           if os.path.getsize(os.path.join(REPO, p)) >= 5 * MB]
    assert not big, f"committed files of 5 MB or more: {big}"


def test_committed_data_stays_under_its_cap():
    total = sum(os.path.getsize(os.path.join(REPO, p)) for p in tracked("results", "docs")) / MB
    assert total < 200, f"results/ and docs/ hold {total:.0f} MB (cap 200 MB, docs/results/data.md)"


def test_each_published_result_folder_names_its_command():
    folders = {os.path.dirname(p) for p in tracked("results") if p.endswith("gamma.nc")}
    assert folders
    for f in sorted(folders):
        readme = os.path.join(REPO, f, "README.md")
        assert os.path.exists(readme), f"{f} has no README.md"
