"""The documentation site builds strictly, reads offline, and its generated pages cover their sources."""

import argparse
import json
import re
import shlex
import shutil
import subprocess
import sys

import pandas as pd
import pytest

import brainprog
from brainprog.cli.main import build_parser
from brainprog.paths import checkout_root

ROOT = checkout_root()


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    command = [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "-f", str(ROOT / "mkdocs.yml")]
    done = subprocess.run(
        [*command, "-d", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return out


def _verbs() -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_the_site_needs_no_network(site):
    for page in site.rglob("*.html"):
        loaded = re.findall(r'<(?:script|link|img)[^>]+(?:src|href)="(https?:)?//', page.read_text(encoding="utf-8"))
        assert not loaded, f"{page.relative_to(site)} loads from the network"


def test_the_cli_reference_names_every_verb_and_option(site):
    page = (site / "reference" / "cli.html").read_text(encoding="utf-8")
    for name, parser in _verbs().items():
        assert f'id="{name}"' in page, name
        for action in parser._actions:
            for option in action.option_strings:
                assert option in page, (name, option)


def test_the_api_reference_documents_every_function(site):
    page = (site / "reference" / "api.html").read_text(encoding="utf-8")
    for name in brainprog.API:
        assert f'id="brainprog.api.{name}"' in page, name


def test_every_results_folder_is_on_the_current_page_or_in_the_archive(site):
    named = (site / "results" / "current.html").read_text(encoding="utf-8")
    named += (ROOT / "benchmarks" / "RESULTS.md").read_text(encoding="utf-8")
    for folder in sorted(p for p in (ROOT / "results").iterdir() if p.is_dir()):
        assert f"results/{folder.name}/" in named or f"results/{folder.name}`" in named, folder.name


def test_every_list_renders_as_a_list(site):
    # Markdown needs a blank line between a paragraph and its list; without one the items run into the text
    for page in sorted(site.rglob("*.html")):
        for paragraph in re.findall(r"<p>(.*?)</p>", page.read_text(encoding="utf-8"), flags=re.S):
            assert not re.search(r"\n(- |\* )", paragraph), f"{page.relative_to(site)}: {paragraph[:80]!r}"


def test_the_command_examples_parse():
    parser = build_parser()
    examples = []
    for page in sorted((ROOT / "docs").rglob("*.md")):
        for block in re.findall(r"```sh\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S):
            for line in block.splitlines():
                line = line.split("  #")[0].strip().removeprefix(".venv/bin/")
                if line.startswith("brainprog "):
                    examples.append((page.name, shlex.split(line)[1:]))
    assert len(examples) > 20
    for page, argv in examples:
        try:
            parser.parse_args(argv)
        except SystemExit:
            pytest.fail(f"{page}: brainprog {' '.join(argv)} does not parse")


def _results_page(root):
    sys.path.insert(0, str(ROOT / "docs" / "hooks"))
    try:
        import results_page
    finally:
        sys.path.remove(str(ROOT / "docs" / "hooks"))
    return results_page.markdown(root)


def test_the_current_page_follows_renamed_results_folders(tmp_path):
    root = tmp_path / "results"
    shutil.copytree(ROOT / "results", root, ignore=shutil.ignore_patterns("*.py", "stacks"))
    (tmp_path / "experiments").symlink_to(ROOT / "experiments")
    renamed = {}
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        renamed[folder.name] = f"{folder.name}_renamed"
        folder.rename(root / renamed[folder.name])
    page = _results_page(root)
    for old, new in renamed.items():
        assert f"`results/{new}/" in page, new
        assert f"`results/{old}/" not in page, old
    best = max(
        (pd.read_csv(p).test_f.mean(), p.parent.name)
        for p in root.glob("*/results.csv")
        if "horse" in json.loads((p.parent / "experiment.json").read_text())["config"]["data"]["path"]
        and json.loads((p.parent / "experiment.json").read_text())["config"]["gp"].get("objectives", ["f"]) == ["f"]
    )
    headline = page[page.index("## Headline numbers") : page.index("\n## ", page.index("## Headline numbers") + 1)]
    assert f"{best[0]:.3f}" in headline and f"--out results/{best[1]} " in headline


def test_the_primitive_sets_are_generated_with_the_papers_names(site):
    from brainprog.primitives import TREE_KINDS

    page = (site / "concepts" / "dorsal-stream.html").read_text(encoding="utf-8")
    assert "generated from the registry" not in page
    for kind in TREE_KINDS:
        for name in kind.functions:
            assert f"<code>{name}</code>" in page, name
    assert "CM<sub>I</sub>" in page and "G<sub>σ=1</sub>" in page and "EVO<sub>O</sub>" in page


def test_the_current_page_shows_a_folder_s_committee_per_fold(tmp_path, sample_dir):
    """An evolution with protocol.committee gets a second row, its committees' mean test F over the folds,
    and a headline row."""
    from brainprog.cli import main

    config = tmp_path / "committee.toml"
    config.write_text(
        f'name = "committee"\nseed = 5\n[data]\npath = "{sample_dir / "weizmann_horse"}"\nresolution = [48, 36]\n'
        'folds = 3\n[protocol]\nruns_per_fold = 2\ncommittee = "auto"\n[gp]\npopulation = 8\ngenerations = 2\n'
    )
    root = tmp_path / "results"
    assert main(["evolve", str(config), "--out", str(root / "committee"), "--quiet"]) == 0
    runs = pd.read_csv(root / "committee" / "results.csv")
    mean = runs.groupby("fold").committee_test_f.first().mean()
    page = _results_page(root)
    assert f"| `results/committee/`, committee per fold | 3 folds | {mean:.3f} ± " in page
    assert "A committee of each fold's runs on the horses" in page
