"""Every tree kind, function and terminal has the papers' name, in the figures' and the pages' forms."""

import pandas as pd
import pytest

from brainprog.primitives import PRIMITIVES, TERMINALS, TREE_KINDS
from brainprog.primitives.names import as_html, as_mathtext, paper_name
from brainprog.reports.figures import usage_figure


def test_every_registered_name_has_a_paper_name():
    names = [kind.name for kind in TREE_KINDS] + list(PRIMITIVES) + list(TERMINALS)
    for kind in TREE_KINDS:
        names += [*kind.functions, *kind.file_terminal_names()]
    for name in names:
        assert paper_name(name), name
    assert len({paper_name(n) for n in PRIMITIVES}) == len(PRIMITIVES)  # no two functions read alike
    assert len({paper_name(n) for n in TERMINALS}) == len(TERMINALS)


@pytest.mark.parametrize(
    ("name", "paper", "html", "mathtext"),
    [
        ("Dx_CM_I", "D_{x}(CM_{I})", "D<sub>x</sub>(CM<sub>I</sub>)", r"$\mathregular{D_{x}(CM_{I})}$"),
        ("G1_Im", "G_{σ=1}(I_{m})", "G<sub>σ=1</sub>(I<sub>m</sub>)", r"$\mathregular{G_{σ=1}(I_{m})}$"),
        ("exp_k", "exp(x, k)", "exp(x, k)", "exp(x, k)"),
        ("abs_sub", "|−|", "|−|", "|−|"),
        ("square", "x^{2}", "x<sup>2</sup>", r"$\mathregular{x^{2}}$"),
        ("log2", "log_{2} x", "log<sub>2</sub> x", r"$\mathregular{log_{2}\ x}$"),
        ("hitmiss_disk", "hit-miss_{disk}", "hit-miss<sub>disk</sub>", "$\\mathregular{hit\u2011miss_{disk}}$"),
        ("EVO_O", "EVO_{O}", "EVO<sub>O</sub>", r"$\mathregular{EVO_{O}}$"),
        ("rgopon", "rgopon", "rgopon", "rgopon"),
        ("Iap", "I_{ap}", "I<sub>ap</sub>", r"$\mathregular{I_{ap}}$"),
    ],
)
def test_known_names_in_both_forms(name, paper, html, mathtext):
    assert paper_name(name) == paper
    assert as_html(paper_name(name)) == html
    assert as_mathtext(paper_name(name)) == mathtext


def test_an_unknown_name_is_a_key_error():
    with pytest.raises(KeyError):
        paper_name("nonsense")


def test_the_usage_figure_names_primitives_as_the_papers_do():
    usage = pd.DataFrame(
        [
            ("EFI", "terminal", "Dx_CM_I", 3, 1.0),
            ("EFI", "function", "abs_add", 2, 0.5),
            ("EVO_C", "function", "exp_k", 1, 0.5),
        ],
        columns=["kind", "role", "name", "count", "programs"],
    )
    figure = usage_figure(usage, programs=2, readers={"EVO_C": 1})
    ticks = {label.get_text() for axes in figure.axes for label in axes.get_yticklabels()}
    assert {as_mathtext("D_{x}(CM_{I})"), "|+|", "exp(x, k)"} <= ticks
    assert not ticks & {"Dx_CM_I", "abs_add", "exp_k"}
    titles = " ".join(axes.get_title() for axes in figure.axes)
    assert as_mathtext("EVO_{C}") in titles
