"""The documentation site builds strictly, reads offline, and its generated pages cover their sources."""

import argparse
import re
import shlex
import subprocess
import sys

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
