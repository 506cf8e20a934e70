"""Exporting programs in four forms: readable text, a standalone Python module, JSON, a C++ source.

The Python module needs NumPy and OpenCV only: it embeds ``primitives/kernels.py``
and ``brainprog/ads/skeleton.py`` and spells the program out as one named line per node.
The C++ source (:mod:`brainprog.programs.cpp_export`) needs a compiler and OpenCV's C++ library.
A committee is exported in the same four forms, each member simplified on its own.
The text, Python and C++ forms are simplified by default (exact rewrites, see
:mod:`brainprog.programs.simplify`); the JSON form is the program as given unless asked.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

from brainprog import __version__
from brainprog.ads import skeleton
from brainprog.ads.saliency import StreamParams
from brainprog.errors import ProgramError
from brainprog.primitives import TERMINALS, kernels
from brainprog.primitives.catalogue import OPPONENTS, PRIORS
from brainprog.programs.committee import Committee, committee_text
from brainprog.programs.cpp_export import cmake_lists, committee_cpp, program_cpp
from brainprog.programs.files import Loaded, save_committee_file, save_program_file
from brainprog.programs.json_form import LoadedProgram
from brainprog.programs.simplify import simplify as simplify_program
from brainprog.programs.text_form import cm_order, meta_lines, params_line, program_text, summary_lines
from brainprog.programs.trees import (
    CM_OF_KIND,
    Program,
    reads_prior,
    terminal_names,
    tree_steps,
    tree_text,
    used_maps,
)
from brainprog.safety import write_atomic

__all__ = [
    "FORMATS",
    "SUFFIXES",
    "RUN_FORMATS",
    "META_WIDTH",
    "program_python",
    "committee_python",
    "output_format",
    "export_program",
    "export_committee",
    "export_loaded",
    "loaded_text",
    "write_all_forms",
]

FORMATS = ("text", "python", "json", "cpp")
SUFFIXES = {"text": ".txt", "python": ".py", "json": ".json", "cpp": ".cpp"}
RUN_FORMATS = ("text", "python", "json")
"""The forms :func:`write_all_forms` writes into a run folder."""
META_WIDTH = 160
"""Longest metadata value shown in the text and Python headers (the JSON form keeps it all)."""
_VARIABLE_PREFIX = {"EVO_O": "o", "EVO_C": "c", "EVO_S": "s", "EFI": "e"}


# --- the standalone Python module ----------------------------------------------


def _embedded_source(module) -> str:
    """A module's source minus its docstring and its cv2 / numpy / primitives.kernels imports."""
    source = inspect.getsource(module)
    drop = set()
    for index, node in enumerate(ast.parse(source).body):
        docstring = index == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
        imports = (isinstance(node, ast.Import) and all(a.name in ("cv2", "numpy") for a in node.names)) or (
            isinstance(node, ast.ImportFrom) and node.module == "brainprog.primitives.kernels"
        )
        if docstring or imports:
            drop.update(range(node.lineno, node.end_lineno + 1))
    lines = [line for number, line in enumerate(source.splitlines(), 1) if number not in drop]
    return "\n".join(lines).strip("\n")


def _tree_function(kind_name: str, tree, prefix: str = "") -> list[str]:
    """``def evo_o(channels):`` ... one named line per node, in evaluation order (the name after ``prefix``)."""
    source = "cms" if kind_name == "EFI" else "channels"
    steps, result = tree_steps(tree, _VARIABLE_PREFIX[kind_name])
    body = []
    for step in steps:
        if step.primitive is None:
            terminal = TERMINALS[step.variable]
            value = (
                f'{source}["{terminal.base}"]'
                if terminal.derivative is None
                else f'finite({terminal.derivative}({source}["{terminal.base}"]))'
            )
            body.append(f"    {step.variable} = {value}  # {terminal.summary}")
        else:
            call = step.primitive.call_source(list(step.args))
            body.append(f"    {step.variable} = finite({call})  # {step.primitive.summary}")
    return [
        f"def {prefix}{kind_name.lower()}({source}):",
        f'    """{kind_name} = {tree_text(tree)}"""',
        *body,
        f"    return {result}",
        "",
        "",
    ]


def _uses_opponents(program: Program, kinds: list[str]) -> bool:
    return any(TERMINALS[name].base in OPPONENTS for kind in kinds for name in terminal_names(program.tree(kind)))


_MAIN = '''


def main(argv):
    """python THIS.py IMAGE OUT.png: write the proto-object of IMAGE (as evolved) as a 0/255 PNG."""
    if len(argv) != 3:
        print(f"usage: python {argv[0]} IMAGE OUT.png", file=sys.stderr)
        return 2
    bgr = cv2.imread(argv[1], cv2.IMREAD_COLOR)
    if bgr is None:
        print(f"{argv[0]}: cannot read image {argv[1]}", file=sys.stderr)
        return 2
    mask = proto_object_as_evolved(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    try:
        written = cv2.imwrite(argv[2], mask.astype(np.uint8) * 255)
    except cv2.error:
        written = False
    if not written:
        print(f"{argv[0]}: cannot write {argv[2]}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
'''


def _resolution_literal(meta: dict | None) -> str:
    resolution = (meta or {}).get("resolution")
    return "None" if resolution is None else repr(tuple(int(v) for v in resolution))


def _skeleton_lines(doc: list[str]) -> list[str]:
    """The module's docstring, imports and the embedded fixed skeleton."""
    return [
        'r"""' + "\n".join(doc) + '\n"""',
        "import sys",
        "",
        "import cv2",
        "import numpy as np",
        "",
        f"# ---- {kernels.__name__} ----",
        _embedded_source(kernels),
        "",
        "",
        f"# ---- {skeleton.__name__} ----",
        _embedded_source(skeleton),
        "",
        "",
        "# ---- the program ----",
        "skeleton_proto_object = proto_object  # skeleton.proto_object(saliency, shape, threshold)",
        "",
        "",
    ]


def _program_functions(program: Program, params: StreamParams, prefix: str = "") -> list[str]:
    """The tree functions and ``conspicuity_maps`` / ``saliency_map`` of one program, named after ``prefix``."""
    used = cm_order(used_maps(program.tree("EFI")))
    kinds = [kind for kind, cm in CM_OF_KIND.items() if cm in used]
    read = used + (list(PRIORS) if reads_prior(program.tree("EFI")) else [])
    cs = (
        f"centres={tuple(params.centres)!r}, deltas={tuple(params.deltas)!r}, "
        f"cm_level={params.cm_level!r}, levels={params.levels!r}"
    )
    visual_maps = {
        "CM_I": "intensity(channels)",
        **{cm: f"{prefix}{k.lower()}(channels)" for k, cm in CM_OF_KIND.items()},
    }
    maps = [f'        "{cm}": conspicuity({visual_maps[cm]}, {cs}),' for cm in used]
    if reads_prior(program.tree("EFI")):
        shape = f"level_shape(rgb.shape[:2], {params.cm_level!r}, {params.levels!r})"
        maps += [f'        "{name}": centre_prior({shape}),' for name in PRIORS]
    lines = []
    for kind in [*kinds, "EFI"]:
        lines += _tree_function(kind, program.tree(kind), prefix)
    taught = program.reads_appearance
    signature, passed = ("rgb, appearance=None", "rgb, appearance") if taught else ("rgb", "rgb")
    appearance_lines = [
        "    if appearance is None:",
        '        raise ValueError("this program reads Iap: pass appearance=, a taught model\'s P(object | colour)")',
        '    channels["Iap"] = np.asarray(appearance, np.float32)',
    ]
    return lines + [
        f"def {prefix}conspicuity_maps({signature}):",
        f'    """The maps the EFI reads ({", ".join(read)}) of an HxWx3 uint8 RGB image."""',
        "    channels = colour_channels(rgb)",
        *(["    channels.update(opponents(channels))"] if _uses_opponents(program, kinds) else []),
        *(appearance_lines if taught else []),
        "    return {",
        *maps,
        "    }",
        "",
        "",
        f"def {prefix}saliency_map({signature}):",
        f'    """The saliency map SM (float32, pyramid level {params.cm_level}) of an HxWx3 uint8 RGB image."""',
        '    with np.errstate(all="ignore"):',
        f"        return {prefix}efi({prefix}conspicuity_maps({passed}))",
        "",
        "",
    ]


def _proto_object_lines(signature: str, passed: str, threshold: float, meta: dict | None) -> list[str]:
    """``proto_object``, ``EVALUATION_RESOLUTION`` and ``proto_object_as_evolved`` (after ``saliency_map``)."""
    return [
        f"def proto_object({signature}):",
        '    """The proto-object (HxW bool mask) of an HxWx3 uint8 RGB image, at the image\'s own size."""',
        f"    return skeleton_proto_object(saliency_map({passed}), rgb.shape[:2], {threshold!r})[0]",
        "",
        "",
        f"EVALUATION_RESOLUTION = {_resolution_literal(meta)}",
        '"""(width, height) the program was evolved at, or None: what brainprog detect/track run it at."""',
        "",
        "",
        "def proto_object_as_evolved(rgb):",
        '    """The proto-object computed at EVALUATION_RESOLUTION and mapped back to the image\'s size."""',
        "    size = (rgb.shape[1], rgb.shape[0])",
        "    if EVALUATION_RESOLUTION is None or size == EVALUATION_RESOLUTION:",
        "        return proto_object(rgb)",
        "    small = proto_object(cv2.resize(rgb, EVALUATION_RESOLUTION, interpolation=cv2.INTER_AREA))",
        "    return cv2.resize(small.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST).astype(bool)",
    ]


_SKELETON_NOTE = [
    "The program is at the end of this file, after the fixed skeleton (brainprog's",
    "primitives/kernels.py and brainprog/ads/skeleton.py, verbatim but for their docstrings and imports).",
]


def program_python(
    program: Program, params: StreamParams | None = None, meta: dict | None = None, notes: list[str] = ()
) -> str:
    """Source of a standalone module computing the program's saliency map and proto-object.

    Only the conspicuity maps the EFI reads are computed, as in :func:`brainprog.stream.saliency`.
    """
    params = params or StreamParams()
    doc = [
        f"Brain program exported by brainprog {__version__}: standalone, NumPy and OpenCV only.",
        "",
        *program.text_lines(),
        "",
        *summary_lines(program),
        f"Skeleton: {params_line(params)}.",
        *(f"Simplified: {n}" for n in notes),
        *(f"Meta {line}" for line in meta_lines(meta)),
        "",
        "Use: python THIS.py IMAGE OUT.png  (writes the proto-object as a 0/255 PNG), or import it:",
        "saliency_map(rgb) -> float32 array, proto_object(rgb) -> bool array (rgb: HxWx3 uint8),",
        "both at the image's own size; proto_object_as_evolved(rgb) runs at EVALUATION_RESOLUTION",
        "(the size the program was evolved at), as brainprog detect/track and the script do.",
        *(
            [
                "This program reads Iap, a taught appearance model's P(object | colour) map of the image:",
                "pass it as appearance= (brainprog teach writes the model; the script alone cannot run it).",
            ]
            if program.reads_appearance
            else []
        ),
        *_SKELETON_NOTE,
    ]
    signature, passed = ("rgb, appearance=None", "rgb, appearance") if program.reads_appearance else ("rgb", "rgb")
    lines = [
        *_skeleton_lines(doc),
        *_program_functions(program, params),
        *_proto_object_lines(signature, passed, params.proto_threshold, meta),
    ]
    return "\n".join(lines) + _MAIN


def committee_python(committee: Committee, notes: list[list[str]] | None = None) -> str:
    """Source of a standalone module computing every member's saliency map, their combination and proto-object.

    ``notes`` holds each member's simplification notes.
    """
    notes = notes or [[] for _ in committee.members]
    weights = None if committee.weights is None else tuple(float(w) for w in committee.weights)
    doc = [
        f"Committee of {len(committee.members)} brain programs exported by brainprog {__version__}: standalone, "
        "NumPy and OpenCV only.",
        f"Saliency map: combine_saliency of the members' maps, rule {committee.rule!r}, weights {weights!r};",
        f"proto-object threshold {committee.proto_threshold}.",
    ]
    for index, (member, member_notes) in enumerate(zip(committee.members, notes), 1):
        doc += ["", f"Member {index} (m{index}_saliency_map), skeleton: {params_line(member.params)}."]
        doc += [*member.program.text_lines(), *(f"Simplified: {n}" for n in member_notes)]
    doc += [
        *(f"Meta {line}" for line in meta_lines(committee.meta)),
        "",
        "Use: python THIS.py IMAGE OUT.png  (writes the proto-object as a 0/255 PNG), or import it:",
        "saliency_map(rgb) -> float32 array, proto_object(rgb) -> bool array (rgb: HxWx3 uint8),",
        "both at the image's own size; proto_object_as_evolved(rgb) runs at EVALUATION_RESOLUTION,",
        "as brainprog detect/track and the script do.",
        *_SKELETON_NOTE,
    ]
    lines = _skeleton_lines(doc)
    for index, member in enumerate(committee.members, 1):
        lines += [f"# ---- member {index} ----", "", ""]
        lines += _program_functions(member.program, member.params, f"m{index}_")
    members = ", ".join(f"m{index}_saliency_map" for index in range(1, len(committee.members) + 1))
    lines += [
        "# ---- the combination ----",
        f"MEMBERS = ({members},)",
        f"RULE = {committee.rule!r}",
        f"WEIGHTS = {weights!r}",
        "",
        "",
        "def saliency_map(rgb):",
        '    """The committee\'s saliency map: combine_saliency(each member\'s map, RULE, WEIGHTS)."""',
        "    return combine_saliency([member(rgb) for member in MEMBERS], RULE, WEIGHTS)",
        "",
        "",
        *_proto_object_lines("rgb", "rgb", committee.proto_threshold, committee.meta),
    ]
    return "\n".join(lines) + _MAIN


# --- writing --------------------------------------------------------------------


def output_format(requested: str | None, out: Path) -> str:
    """The requested format, else the one the suffix of ``out`` names."""
    if requested is not None:
        return requested
    by_suffix = {suffix: fmt for fmt, suffix in SUFFIXES.items()}
    if out.suffix.lower() not in by_suffix:
        raise ProgramError(f"{out}: cannot tell the format from the suffix; give --format {'|'.join(FORMATS)}")
    return by_suffix[out.suffix.lower()]


def _write_cpp(path: Path, source: str) -> Path:
    """Write a C++ source and, next to it, the ``CMakeLists.txt`` building it."""
    write_atomic(path.with_name("CMakeLists.txt"), cmake_lists(path.name))
    return write_atomic(path, source)


def export_program(
    program: Program,
    params: StreamParams | None,
    fmt: str,
    path: Path,
    meta: dict | None = None,
    *,
    simplify: bool | None = None,
) -> Path:
    """Write ``program`` to ``path`` in one form: ``text``, ``python``, ``json`` or ``cpp``.

    The ``cpp`` form also writes a ``CMakeLists.txt`` next to the source (it builds the source's stem).
    ``simplify`` (default: yes but for json) applies the exact rewrites;
    only the JSON form then also replaces unused trees by a terminal (the text form marks
    them [unused], the Python module does not compute them). What was removed is recorded.
    """
    if fmt not in FORMATS:
        raise ProgramError(f"unknown export format {fmt!r} (choose from {', '.join(FORMATS)})")
    params = params or StreamParams()
    notes: list[str] = []
    if fmt != "json" if simplify is None else simplify:
        simplified = simplify_program(program, dead_trees=fmt == "json")
        program, notes = simplified.program, simplified.lines()
    if fmt == "json":
        return save_program_file(
            path, program, params=params, meta={**(meta or {}), "simplified": notes} if notes else meta
        )
    if fmt == "cpp":
        return _write_cpp(path, program_cpp(program, params, meta, notes))
    write = program_text if fmt == "text" else program_python
    return write_atomic(path, write(program, params, meta, notes))


def export_committee(committee: Committee, fmt: str, path: Path, *, simplify: bool | None = None) -> Path:
    """Write ``committee`` to ``path`` in one form: ``text``, ``python``, ``json`` or ``cpp`` (as
    :func:`export_program`, each member simplified on its own)."""
    if fmt not in FORMATS:
        raise ProgramError(f"unknown export format {fmt!r} (choose from {', '.join(FORMATS)})")
    members, notes = committee.members, [[] for _ in committee.members]
    if fmt != "json" if simplify is None else simplify:
        simplified = [simplify_program(m.program, dead_trees=fmt == "json") for m in members]
        members = [LoadedProgram(s.program, m.params, m.meta) for s, m in zip(simplified, members)]
        notes = [s.lines() for s in simplified]
    committee = Committee(members, committee.rule, committee.weights, committee.proto_threshold, committee.meta)
    if fmt == "json":
        return save_committee_file(path, committee)
    if fmt == "cpp":
        return _write_cpp(path, committee_cpp(committee, notes))
    write = committee_text if fmt == "text" else committee_python
    return write_atomic(path, write(committee, notes))


def export_loaded(loaded: Loaded, fmt: str, path: Path, *, simplify: bool | None = None) -> Path:
    """Write what a program file holds (a program or a committee) in one form."""
    if isinstance(loaded, Committee):
        return export_committee(loaded, fmt, path, simplify=simplify)
    return export_program(loaded.program, loaded.params, fmt, path, loaded.meta, simplify=simplify)


def loaded_text(loaded: Loaded) -> str:
    """The readable form of what a program file holds (``brainprog show``), as given (not simplified)."""
    if isinstance(loaded, Committee):
        return committee_text(loaded)
    return program_text(loaded.program, loaded.params, loaded.meta)


def write_all_forms(
    run_dir_or_prefix: Path, program: Program, params: StreamParams | None, meta: dict | None = None
) -> dict[str, Path]:
    """Write best.json (as given), best.py and best.txt (simplified) into a run folder.

    An existing folder gets ``best.*``; any other path is a prefix (``out/run3`` -> ``out/run3.json`` ...).
    """
    target = Path(run_dir_or_prefix)
    prefix = target / "best" if target.is_dir() else target
    paths = {fmt: prefix.with_name(prefix.name + SUFFIXES[fmt]) for fmt in RUN_FORMATS}
    for fmt, path in paths.items():
        export_program(program, params, fmt, path, meta)
    return paths
