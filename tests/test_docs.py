"""The documentation runs: every python block of docs/python-api.md and the README's
quickstart execute as written, and the public names listed are ``linterp.__all__``."""

import re

from helpers import ROOT

import linterp as L


def _blocks(text):
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_python_api_examples_run(tmp_path, monkeypatch):
    """In a fresh directory: the examples that read a tuning table read a small one made
    here at the path the page names (the tests never read results/)."""
    from helpers import small_config

    from linterp.io.results import write_tune
    from linterp.tuning import tune

    monkeypatch.chdir(tmp_path)
    write_tune(tune(small_config(), 2, n=6, seed=0, jobs=1), tmp_path / "results")
    blocks = _blocks((ROOT / "docs" / "python-api.md").read_text())
    assert len(blocks) >= 3
    for code in blocks:
        exec(compile(code, "docs/python-api.md", "exec"), {"__name__": "__doc_example__"})


def test_compiled_loop_example_runs():
    blocks = _blocks((ROOT / "docs" / "compiled-loop.md").read_text())
    assert len(blocks) == 1
    exec(compile(blocks[0], "docs/compiled-loop.md", "exec"), {"__name__": "__doc_example__"})


def test_readme_quickstart_runs():
    blocks = _blocks((ROOT / "README.md").read_text())
    assert len(blocks) == 1
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "__doc_example__"})


def test_python_api_lists_every_public_name():
    section = (
        (ROOT / "docs" / "python-api.md")
        .read_text()
        .split("\n## Public names\n", 1)[1]
        .split("\n## ", 1)[0]
    )
    listed = set(re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", section))
    assert listed == set(L.__all__)


def _tracked() -> set[str]:
    """The files git tracks (and their directories), relative to the repository root."""
    import shutil
    import subprocess

    import pytest

    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True)
    files = set(out.stdout.splitlines())
    dirs = {str(p) for f in files for p in __import__("pathlib").PurePosixPath(f).parents}
    return files | dirs


# [text](target) and ![alt](target); the target ends at whitespace or ")"
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)")


def test_every_relative_link_of_the_docs_points_at_a_tracked_file():
    """A link to a file that is not tracked (a raw output that a make target writes, a
    moved benchmark file) is dead on a fresh clone and on the repository's web page."""
    import posixpath

    tracked = _tracked()
    dead = []
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        base = posixpath.dirname(doc.relative_to(ROOT).as_posix())
        for target in _LINK.findall(doc.read_text(encoding="utf-8")):
            path = target.split("#", 1)[0]
            if not path or re.match(r"^[a-z][a-z0-9+.-]*:", path):  # anchors, URLs
                continue
            rel = posixpath.normpath(posixpath.join(base, path))
            if rel not in tracked:
                dead.append(f"{doc.name}: {target}")
    assert not dead, dead


def test_readme_quickstart_prints_what_it_says(capsys):
    """The output the README's comment shows is what the block prints, and the table it
    describes has the columns and rows it names."""
    (block,) = _blocks((ROOT / "README.md").read_text())
    said = re.search(r"# .*prints: (.+)", block).group(1).strip()
    names = re.search(r"rows: (.+)", block).group(1).split(", ")
    rows = int(re.search(r"of (\d+) rows", block).group(1))
    scope = {"__name__": "__doc_example__"}
    exec(compile(block, "README.md", "exec"), scope)
    assert capsys.readouterr().out.splitlines()[0] == said
    df = scope["result"].to_pandas(0)
    assert list(df.columns) == names and len(df) == rows
