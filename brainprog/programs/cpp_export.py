"""Exporting a program or a committee as a self-contained C++17 source that needs a compiler and OpenCV's C++
library only.

The source holds the fixed skeleton (``cpp/skeleton.cpp``, a port of :mod:`brainprog.ads.skeleton`), every
kernel of :data:`KERNELS` (a port of ``primitives/kernels.py``), the program as one named line per node,
and a ``main`` (``cpp/main.cpp``): ``./best IMAGE OUT.png [SALIENCY.tiff]`` or ``./best --frames DIR``.
A committee's source holds each member in a namespace of its own (``m1``, ``m2``, ... with its skeleton
parameters) and the combination (``cpp/combination.cpp``, a port of ``combine_saliency``).
:data:`CMAKE_LISTS` builds it.
"""

from __future__ import annotations

from importlib import resources

from brainprog import __version__, allocator
from brainprog.ads import skeleton
from brainprog.ads.saliency import StreamParams
from brainprog.errors import ProgramError
from brainprog.primitives import PRIMITIVES, TERMINALS, kernels
from brainprog.primitives.catalogue import APPEARANCE, PRIORS
from brainprog.programs.committee import Committee
from brainprog.programs.text_form import cm_order, meta_lines, params_line, summary_lines
from brainprog.programs.trees import CM_OF_KIND, Program, reads_prior, tree_steps, tree_text, used_maps

__all__ = ["KERNELS", "CMAKE_LISTS", "program_cpp", "committee_cpp", "cmake_lists"]

_IMAGE = "const cv::Mat& a"
_PAIR = "const cv::Mat& a, const cv::Mat& b"


def _pixelwise(expression: str) -> str:
    """A one-image kernel computing ``expression`` of each pixel ``x``."""
    return f"({_IMAGE}) {{ return map1(a, [](float x) {{ return {expression}; }}); }}"


def _pairwise(expression: str) -> str:
    """A two-image kernel computing ``expression`` of each pair of pixels ``x``, ``y``."""
    return f"({_PAIR}) {{ return map2(a, b, [](float x, float y) {{ return {expression}; }}); }}"


def _filter(call: str) -> str:
    """A one-image kernel writing ``out`` with one OpenCV ``call``."""
    return f"({_IMAGE}) {{ cv::Mat out; {call}; return out; }}"


def _sobel(dx: int, dy: int, scale: float) -> str:
    return _filter(f"cv::Sobel(a, out, CV_32F, {dx}, {dy}, 3, {scale}, 0, cv::BORDER_REFLECT)")


def _gauss(sigma: float) -> str:
    return _filter(f"cv::GaussianBlur(a, out, cv::Size(0, 0), {sigma}, 0, cv::BORDER_REFLECT)")


def _morphology(operation: str, element: str) -> str:
    return _filter(f"cv::morphologyEx(a, out, {operation}, {element}, cv::Point(-1, -1), 1, cv::BORDER_REFLECT)")


KERNELS = {
    # arithmetic, pixel by pixel (float32, as NumPy computes it)
    "add": _pairwise("x + y"),
    "abs_add": _pairwise("std::fabs(x + y)"),
    "sub": _pairwise("x - y"),
    "abs_sub": _pairwise("std::fabs(x - y)"),
    "absolute": _pixelwise("std::fabs(x)"),
    "mul": _pairwise("x * y"),
    "div": _pairwise("std::fabs(y) > EPS32 ? x / y : 0.0f"),
    "square": _pixelwise("x * x"),
    "sqrt": _pixelwise("std::sqrt(std::fabs(x))"),
    "log2": _pixelwise("std::fabs(x) > EPS32 ? std::log2(std::fabs(x)) : 0.0f"),
    "half": _pixelwise("x * 0.5f"),
    "exp": _pixelwise("exp32(std::min(std::max(x, -EXP_LIMIT32), EXP_LIMIT32))"),
    "scaled_exp": (
        "(const cv::Mat& a, double k) { const float k32 = static_cast<float>(k); return map1(a, [=](float x) "
        "{ return exp32(std::min(std::max(x * k32, -EXP_LIMIT32), EXP_LIMIT32)); }); }"
    ),
    "complement": _pixelwise("1.0f - x"),
    "thresh": (
        f"({_IMAGE}) {{ const double m = mean_of(a); return map1(a, [=](float x) {{ return x > m ? 1.0f : 0.0f; }}); }}"
    ),
    "supr": _pairwise("std::max(x, y)"),
    "round_": _pixelwise("std::nearbyint(x)"),
    "floor": _pixelwise("std::floor(x)"),
    "ceil": _pixelwise("std::ceil(x)"),
    # derivatives and smoothing
    "dx": _sobel(1, 0, 0.125),
    "dy": _sobel(0, 1, 0.125),
    "dxx": _sobel(2, 0, 0.25),
    "dyy": _sobel(0, 2, 0.25),
    "dxy": _sobel(1, 1, 0.25),
    "gauss1": _gauss(1.0),
    "gauss2": _gauss(2.0),
    # morphology (grayscale, OpenCV)
    "dilate": (
        "(const cv::Mat& a, const Element& e) "
        "{ cv::Mat out; cv::dilate(a, out, e.hit, cv::Point(-1, -1), 1, cv::BORDER_REFLECT); return out; }"
    ),
    "erode": (
        "(const cv::Mat& a, const Element& e) "
        "{ cv::Mat out; cv::erode(a, out, e.hit, cv::Point(-1, -1), 1, cv::BORDER_REFLECT); return out; }"
    ),
    "hit_or_miss": (
        "(const cv::Mat& a, const Element& e) { cv::Mat fit, around; "
        "cv::erode(a, fit, e.hit, cv::Point(-1, -1), 1, cv::BORDER_REFLECT); "
        "cv::dilate(a, around, e.miss, cv::Point(-1, -1), 1, cv::BORDER_REFLECT); "
        "return map2(fit, around, [](float x, float y) { return std::max(x - y, 0.0f); }); }"
    ),
    "opening": _morphology("cv::MORPH_OPEN", "DISK.hit"),
    "closing": _morphology("cv::MORPH_CLOSE", "DISK.hit"),
    "top_hat": f"({_IMAGE}) {{ return map2(a, opening(a), [](float x, float y) {{ return x - y; }}); }}",
    "bottom_hat": f"({_IMAGE}) {{ return map2(closing(a), a, [](float x, float y) {{ return x - y; }}); }}",
    "boundary": (
        f"({_IMAGE}) {{ cv::Mat e; cv::erode(a, e, SQUARE.hit, cv::Point(-1, -1), 1, cv::BORDER_REFLECT); "
        "return map2(a, e, [](float x, float y) { return x - y; }); }"
    ),
    "binary": (
        f"({_IMAGE}) {{ const double m = mean_of(a); cv::Mat out(a.size(), CV_8U); unsigned char* q = out.data; "
        "const float* p = a.ptr<float>(); for (size_t i = 0, n = a.total(); i < n; ++i) q[i] = p[i] > m; "
        "return out; }"
    ),
    "perim": (
        f"({_IMAGE}) {{ const cv::Mat region = binary(a); cv::Mat inner, out; "
        "cv::erode(region, inner, DIAMOND.hit, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE); "
        "cv::subtract(region, inner, out); out.convertTo(out, CV_32F); return out; }"
    ),
    "skeleton": (
        f"({_IMAGE}) {{ cv::Mat region = binary(a), skel = cv::Mat::zeros(a.size(), CV_8U), opened, thinner; "
        "for (int i = 0; i < SKELETON_MAX_ITERATIONS && cv::countNonZero(region) > 0; ++i) { "
        "cv::morphologyEx(region, opened, cv::MORPH_OPEN, DIAMOND.hit, cv::Point(-1, -1), 1, "
        "cv::BORDER_CONSTANT, 0); skel |= region - opened; "
        "cv::erode(region, thinner, DIAMOND.hit, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, 0); "
        "std::swap(region, thinner); } "
        "skel.convertTo(skel, CV_32F); return skel; }"
    ),
}
"""C++ of each kernel of ``primitives/kernels.py`` (by its Python name; ``binary`` is its ``_binary``): the
parameter list and body of ``cv::Mat k::NAME``. Same border modes, kernel sizes, protections and thresholds;
elementwise ones in float32 as NumPy computes them; each node's output is then clipped by ``finite`` unless the
primitive is ``bounded`` (in range already, as the engine's ``Primitive.apply`` has it)."""

_HELPERS = ("binary", "opening", "closing")
"""Kernels other kernels call, defined first."""

CMAKE_LISTS = """\
cmake_minimum_required(VERSION 3.16)
project({name} LANGUAGES CXX)
# An evolved brain program as C++ (brainprog export --format cpp): cmake -B build && cmake --build build
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_executable({name} {source})
set_target_properties({name} PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
# float32 as NumPy computes it: no fused multiply-adds, no fast math (no errno, no traps: the same values)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options({name} PRIVATE -ffp-contract=off -fno-math-errno -fno-trapping-math)
endif()
# wider vectors for this machine's processor (AVX2 vectorises exp32 and the pixel loops; the values are the
# same): -DNATIVE=OFF for a binary that runs on any processor of its architecture
option(NATIVE "tune for the building machine's processor (-march=native)" ON)
if(NATIVE AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options({name} PRIVATE -march=native)
endif()
target_include_directories({name} PRIVATE ${{OpenCV_INCLUDE_DIRS}})
target_link_libraries({name} PRIVATE ${{OpenCV_LIBS}})
"""
"""The CMakeLists.txt written next to an exported source ({name}: the target, {source}: the file name)."""

_PREFIX = {"EVO_O": "o", "EVO_C": "c", "EVO_S": "s", "EFI": "e"}
_INCLUDES = (
    "algorithm",
    "cctype",
    "cfloat",
    "chrono",
    "cmath",
    "cstdint",
    "cstdio",
    "cstring",
    "ctime",
    "filesystem",
    "initializer_list",
    "map",
    "stdexcept",
    "string",
    "utility",
    "vector",
)


def _resource(name: str) -> str:
    return resources.files("brainprog.programs").joinpath("cpp", name).read_text(encoding="utf-8")


def _kernel_name(name: str) -> str:
    """The kernel (a key of :data:`KERNELS`) of a primitive, or of a derivative terminal; ProgramError if none."""
    kernel = TERMINALS[name].derivative if name in TERMINALS else PRIMITIVES[name].function.__name__
    if kernel not in KERNELS:
        raise ProgramError(f"the C++ export does not know the primitive {name!r} (kernel {kernel}); no C++ form")
    return kernel


def _cpp_param(value) -> str:
    """A primitive's fixed parameter in C++: a structuring element's name is its ``k::`` constant."""
    return f"k::{value.upper()}" if isinstance(value, str) else repr(value)


def _tree_function(kind_name: str, tree) -> list[str]:
    """``cv::Mat evo_o(Channels& channels) {`` ... one named line per node, in evaluation order."""
    efi = kind_name == "EFI"

    def base_map(name: str) -> str:
        return f'cms.at("{name}")' if efi else f'channels["{name}"]'

    steps, result = tree_steps(tree, _PREFIX[kind_name], literal=lambda value: repr(float(value)))
    body = []
    for step in steps:
        if step.primitive is None:
            terminal = TERMINALS[step.variable]
            value = (
                base_map(step.variable)
                if terminal.derivative is None
                else f"finite(k::{_kernel_name(step.variable)}({base_map(terminal.base)}))"
            )
            body.append(f"    const cv::Mat {step.variable} = {value};  // {terminal.summary}")
        else:
            prim = step.primitive
            call = f"k::{_kernel_name(prim.name)}({', '.join([*step.args, *(_cpp_param(p) for p in prim.params)])})"
            value = call if prim.bounded else f"finite({call})"  # a bounded output is in range already
            body.append(f"    const cv::Mat {step.variable} = {value};  // {prim.summary}")
    signature = "const std::map<std::string, cv::Mat>& cms" if efi else "Channels& channels"
    return [
        f"// {kind_name} = {tree_text(tree)}",
        f"cv::Mat {kind_name.lower()}({signature}) {{",
        *body,
        f"    return {result};",
        "}",
        "",
    ]


def _element(mask) -> str:
    values = ", ".join(str(int(v)) for v in mask.ravel())
    return f"element({mask.shape[0]}, {{{values}}})"


def _kernels_source() -> list[str]:
    elements = [
        f"const Element {shape.upper()}{{{_element(hit)}, {_element(miss)}}};"
        for shape, (hit, miss) in kernels.STRUCTURING_ELEMENTS.items()
    ]
    order = [*_HELPERS, *(name for name in KERNELS if name not in _HELPERS)]
    return [
        "// ---- brainprog's primitives/kernels.py in C++: one function per kernel ----",
        "namespace k {",
        "",
        "/** A structuring element and the ring around it (the 'miss' part of hit-or-miss). */",
        "struct Element {",
        "    cv::Mat hit, miss;",
        "};",
        *elements,
        "",
        *(f"cv::Mat {name}{KERNELS[name]}" for name in order),
        "",
        "}  // namespace k",
        "",
    ]


def _fixed_constants() -> list[str]:
    """The kernels' and the allocator's constants."""
    return [
        f"constexpr double BOUND = {kernels.BOUND!r};",
        "constexpr float BOUND32 = static_cast<float>(BOUND);",
        f"constexpr double EPS = {kernels.EPS!r};",
        "constexpr float EPS32 = static_cast<float>(EPS);",
        f"constexpr float EXP_LIMIT32 = static_cast<float>({kernels.EXP_LIMIT!r});",
        f"constexpr int SKELETON_MAX_ITERATIONS = {kernels.SKELETON_MAX_ITERATIONS};",
        f"constexpr int MMAP_THRESHOLD_BYTES = {allocator.MMAP_THRESHOLD_BYTES};",
        f"constexpr int TRIM_THRESHOLD_BYTES = {allocator.TRIM_THRESHOLD_BYTES};",
        "constexpr float INV255 = static_cast<float>(1.0 / 255.0);",
        "constexpr float INV360 = static_cast<float>(1.0 / 360.0);",
        "constexpr float INV3 = static_cast<float>(1.0 / 3.0);",
        "",
    ]


def _stream_constants(params: StreamParams) -> list[str]:
    """A program's skeleton parameters (of its conspicuity maps)."""
    return [
        f"constexpr int LEVELS = {params.levels};",
        f"const std::vector<int> CENTRES{{{', '.join(map(str, params.centres))}}};",
        f"const std::vector<int> DELTAS{{{', '.join(map(str, params.deltas))}}};",
        f"constexpr int CM_LEVEL = {params.cm_level};",
    ]


def _detection_constants(threshold: float, meta: dict | None) -> list[str]:
    """The proto-object's threshold and the evaluation resolution (``meta``'s)."""
    resolution = (meta or {}).get("resolution")
    size = "cv::Size()" if resolution is None else f"cv::Size({int(resolution[0])}, {int(resolution[1])})"
    return [
        f"constexpr double PROTO_THRESHOLD = {threshold!r};",
        "/** (width, height) the program was evolved at and is run at; empty: each image's own size. */",
        f"const cv::Size EVALUATION_RESOLUTION = {size};",
        "",
    ]


_BUILD_AND_USE = [
    "Build: cmake -B build && cmake --build build (the CMakeLists.txt next to this file), or",
    "  g++ -std=c++17 -O3 -march=native -ffp-contract=off -fno-math-errno -fno-trapping-math THIS.cpp "
    "$(pkg-config --cflags --libs opencv4)",
    "Use: ./best IMAGE OUT.png [SALIENCY.tiff]  writes the proto-object as a 0/255 PNG (and SM as float32),",
    "  prints the |SM| peak (x y in the image), max |SM| and the proto-object's pixel count;",
    "  ./best --frames DIR  prints the proto-object's centroid of each image of DIR: NAME X Y.",
    "Both run at EVALUATION_RESOLUTION (the size the program was evolved at), as brainprog detect/track do.",
    "The fixed skeleton and the kernels are brainprog/ads/skeleton.py and primitives/kernels.py in C++;",
]


def _program_functions(program: Program, params: StreamParams) -> list[str]:
    """The tree functions, ``conspicuity_maps`` and ``saliency_map`` of one program; ProgramError when a tree the
    EFI uses needs a primitive :data:`KERNELS` lacks, or a taught appearance model (``Iap``)."""
    if program.reads_appearance:
        raise ProgramError(
            f"the program reads {', '.join(APPEARANCE)}, a taught appearance model's map: no C++ export of it"
        )
    used = cm_order(used_maps(program.tree("EFI")))
    kinds = [kind for kind, cm in CM_OF_KIND.items() if cm in used]
    trees = [line for kind in [*kinds, "EFI"] for line in _tree_function(kind, program.tree(kind))]
    visual_maps = {"CM_I": "intensity", **{cm: kind.lower() for kind, cm in CM_OF_KIND.items()}}
    maps = [
        f'    maps["{cm}"] = conspicuity({visual_maps[cm]}(channels), CENTRES, DELTAS, CM_LEVEL, LEVELS);'
        for cm in used
    ]
    if reads_prior(program.tree("EFI")):
        maps += [f'    maps["{name}"] = centre_prior(level_shape(rgb.size(), CM_LEVEL, LEVELS));' for name in PRIORS]
    return [
        *trees,
        f"/** The maps the EFI reads ({', '.join(used + (list(PRIORS) if reads_prior(program.tree('EFI')) else []))})"
        " of an HxWx3 uint8 RGB image. */",
        "std::map<std::string, cv::Mat> conspicuity_maps(const cv::Mat& rgb) {",
        "    Channels channels(rgb);",
        "    std::map<std::string, cv::Mat> maps;",
        *maps,
        "    return maps;",
        "}",
        "",
        f"/** The saliency map SM (float32, pyramid level {params.cm_level}) of an HxWx3 uint8 RGB image. */",
        "cv::Mat saliency_map(const cv::Mat& rgb) { return efi(conspicuity_maps(rgb)); }",
        "",
    ]


def _source(header: list[str], constants: list[str], program: list[str]) -> str:
    """The whole source: ``header`` as comments, the includes, ``constants``, the skeleton and the kernels,
    ``program`` (defining ``saliency_map``) and ``main``."""
    lines = [
        *(f"// {line}".rstrip() for line in header),
        "",
        *(f"#include <{name}>" for name in _INCLUDES),
        "",
        "#include <opencv2/core.hpp>",
        "#include <opencv2/imgcodecs.hpp>",
        "#include <opencv2/imgproc.hpp>",
        "#ifdef __GLIBC__",
        "#include <malloc.h>",
        "#endif",
        "",
        *constants,
        _resource("skeleton.cpp"),
        *_kernels_source(),
        *program,
        _resource("main.cpp"),
    ]
    return "\n".join(lines)


def program_cpp(
    program: Program, params: StreamParams | None = None, meta: dict | None = None, notes: list[str] = ()
) -> str:
    """Source of a self-contained C++17 program computing the program's saliency map and proto-object.

    Only the conspicuity maps the EFI reads are computed. ProgramError when a tree the EFI uses needs a
    primitive :data:`KERNELS` lacks, or a taught appearance model (``Iap``).
    """
    params = params or StreamParams()
    functions = _program_functions(program, params)
    header = [
        f"Brain program exported by brainprog {__version__}: C++17, needs OpenCV's C++ library only.",
        "",
        *program.text_lines(),
        "",
        *summary_lines(program),
        f"Skeleton: {params_line(params)}.",
        *(f"Simplified: {n}" for n in notes),
        *(f"Meta {line}" for line in meta_lines(meta)),
        "",
        *_BUILD_AND_USE,
        "the program is at the end, before main.",
    ]
    constants = [
        f"// ---- {kernels.__name__} and {skeleton.__name__}: constants; the program's skeleton parameters ----",
        *_fixed_constants(),
        *_stream_constants(params),
        *_detection_constants(params.proto_threshold, meta),
    ]
    return _source(header, constants, ["// ---- the program ----", "", *functions])


def committee_cpp(committee: Committee, notes: list[list[str]] | None = None) -> str:
    """Source of a self-contained C++17 program computing every member's saliency map, their combination
    (:func:`~brainprog.ads.skeleton.combine_saliency`) and its proto-object.

    ``notes`` holds each member's simplification notes. ProgramError naming the member that cannot be
    exported (see :func:`program_cpp`).
    """
    notes = notes or [[] for _ in committee.members]
    weights = committee.weights or (1.0,) * len(committee.members)
    header = [
        f"Committee of {len(committee.members)} brain programs exported by brainprog {__version__}: C++17, needs "
        "OpenCV's C++ library only.",
        f"Saliency map: combine_saliency of the members' maps, rule {committee.rule!r}, weights "
        f"{tuple(float(w) for w in weights)!r}; proto-object threshold {committee.proto_threshold}.",
    ]
    members = []
    for index, (member, member_notes) in enumerate(zip(committee.members, notes), 1):
        try:
            functions = _program_functions(member.program, member.params)
        except ProgramError as exc:
            raise ProgramError(f"member {index}: {exc}") from None
        header += ["", f"Member {index} (namespace m{index}), skeleton: {params_line(member.params)}."]
        header += [*member.program.text_lines(), *(f"Simplified: {n}" for n in member_notes)]
        members += [f"// ---- member {index} ----", f"namespace m{index} {{", ""]
        members += [*_stream_constants(member.params), "", *functions, f"}}  // namespace m{index}", ""]
    header += [
        *(f"Meta {line}" for line in meta_lines(committee.meta)),
        "",
        *_BUILD_AND_USE,
        "the members and their combination are at the end, before main.",
    ]
    constants = [
        f"// ---- {kernels.__name__} and {skeleton.__name__}: constants; the committee's proto-object ----",
        *_fixed_constants(),
        *_detection_constants(committee.proto_threshold, committee.meta),
    ]
    calls = ", ".join(f"m{index}::saliency_map(rgb)" for index in range(1, len(committee.members) + 1))
    combination = [
        _resource("combination.cpp"),
        f"const std::vector<double> WEIGHTS{{{', '.join(repr(float(w)) for w in weights)}}};",
        f"constexpr bool RANK = {'true' if committee.rule == 'rank' else 'false'};  // rule {committee.rule!r}",
        "",
        "/** The committee's saliency map (float32, at the largest member map's size) of an HxWx3 uint8 RGB image. */",
        f"cv::Mat saliency_map(const cv::Mat& rgb) {{ return combine_saliency({{{calls}}}, WEIGHTS, RANK); }}",
        "",
    ]
    return _source(header, constants, [*members, *combination])


def cmake_lists(source_name: str) -> str:
    """The CMakeLists.txt building ``source_name`` (a file name next to it) into an executable of its stem."""
    stem = source_name.rsplit(".", 1)[0]
    target = "".join(c if c.isalnum() or c in "_-" else "_" for c in stem) or "program"
    return CMAKE_LISTS.format(name=target, source=source_name)
