"""Declarations of every primitive and terminal (papers/001 Tables 1-4 plus supr and perim).

One row per primitive: name, kernel, argument types, readable template, summary.
The tree-kind modules (orientation, colour, shape, integration) pick from these.
"""

from brainprog.primitives import kernels as k
from brainprog.primitives.registry import CONSTANT, IMAGE, declare, declare_terminal

__all__ = [
    "COLOUR_CHANNELS",
    "OPPONENTS",
    "APPEARANCE",
    "PRIORS",
    "CONSPICUITY_MAPS",
    "ORIENTATION_DERIVATIVES",
    "INTEGRATION_DERIVATIVES",
]

I1, I2 = (IMAGE,), (IMAGE, IMAGE)

# Arithmetic, pixel by pixel. ``bounded``: the output stays inside the inputs' [-BOUND, BOUND] (see registry.Primitive).
declare("add", k.add, I2, "({0} + {1})", "pixel-wise sum", elementwise=True)
declare("abs_add", k.abs_add, I2, "|{0} + {1}|", "absolute value of the sum", elementwise=True)
declare("sub", k.sub, I2, "({0} - {1})", "pixel-wise difference", elementwise=True)
declare("abs_sub", k.abs_sub, I2, "|{0} - {1}|", "absolute difference", elementwise=True)
declare("abs", k.absolute, I1, "|{0}|", "absolute value", bounded=True, elementwise=True)
declare("mul", k.mul, I2, "({0} * {1})", "pixel-wise product", elementwise=True)
declare("div", k.div, I2, "({0} / {1})", "protected division (0 where the divisor is ~0)", elementwise=True)
declare("square", k.square, I1, "({0})^2", "square", elementwise=True)
declare("sqrt", k.sqrt, I1, "sqrt({0})", "square root of the absolute value", bounded=True, elementwise=True)
declare(
    "log2", k.log2, I1, "log2({0})", "protected log2 of the absolute value (0 near 0)", bounded=True, elementwise=True
)
declare("half", k.half, I1, "({0}/2)", "half", bounded=True, elementwise=True)
declare("exp", k.exp, I1, "exp({0})", "exponential, exponent clipped to +-20", elementwise=True)
declare("exp_k", k.scaled_exp, (IMAGE, CONSTANT), "exp({0}, {1})", "exponential of k times the image", elementwise=True)
declare("complement", k.complement, I1, "complement({0})", "one minus the image", elementwise=True)
declare("thresh", k.thresh, I1, "thresh({0})", "1 above the image mean, else 0", bounded=True)
declare("supr", k.supr, I2, "supr({0}, {1})", "pixel-wise maximum", bounded=True, elementwise=True)
declare("round", k.round_, I1, "round({0})", "round to the nearest integer", bounded=True, elementwise=True)
declare("floor", k.floor, I1, "floor({0})", "round down", bounded=True, elementwise=True)
declare("ceil", k.ceil, I1, "ceil({0})", "round up", bounded=True, elementwise=True)

# Derivatives and smoothing
declare("Dx", k.dx, I1, "Dx({0})", "horizontal derivative (Sobel / 8)")
declare("Dy", k.dy, I1, "Dy({0})", "vertical derivative (Sobel / 8)")
declare("G1", k.gauss1, I1, "G1({0})", "Gaussian smoothing, sigma 1")
declare("G2", k.gauss2, I1, "G2({0})", "Gaussian smoothing, sigma 2")

# Morphology
for _shape in ("diamond", "square", "disk"):
    declare(
        f"dilate_{_shape}",
        k.dilate,
        I1,
        f"dilation_{_shape}({{0}})",
        f"grayscale dilation by a {_shape}",
        params=(_shape,),
        bounded=True,
    )
    declare(
        f"erode_{_shape}",
        k.erode,
        I1,
        f"erosion_{_shape}({{0}})",
        f"grayscale erosion by a {_shape}",
        params=(_shape,),
        bounded=True,
    )
    declare(
        f"hitmiss_{_shape}",
        k.hit_or_miss,
        I1,
        f"hit-miss_{_shape}({{0}})",
        f"grayscale hit-or-miss with a {_shape} and its ring",
        params=(_shape,),
    )
declare("skeleton", k.skeleton, I1, "skeleton({0})", "morphological skeleton of the above-mean region", bounded=True)
declare("boundary", k.boundary, I1, "boundary({0})", "image minus its 3x3 erosion")
declare("perim", k.perim, I1, "perim({0})", "perimeter of the above-mean region", bounded=True)
declare("top_hat", k.top_hat, I1, "top-hat({0})", "image minus its opening (disk 5)")
declare("bottom_hat", k.bottom_hat, I1, "bottom-hat({0})", "closing (disk 5) minus the image")
declare("open", k.opening, I1, "open({0})", "opening by a disk of diameter 5", bounded=True)
declare("close", k.closing, I1, "close({0})", "closing by a disk of diameter 5", bounded=True)

# Terminals
COLOUR_CHANNELS = {
    "Ir": "red (RGB)",
    "Ig": "green (RGB)",
    "Ib": "blue (RGB)",
    "Ic": "cyan (CMYK)",
    "Im": "magenta (CMYK)",
    "Iy": "yellow (CMYK)",
    "Ik": "black (CMYK)",
    "Ih": "hue (HSV)",
    "Is": "saturation (HSV)",
    "Iv": "value (HSV)",
}
OPPONENTS = {"rgopon": "red-green opponency (Itti-Koch)", "byopon": "blue-yellow opponency (Itti-Koch)"}
APPEARANCE = {"Iap": "P(object | colour), the back-projection of the taught appearance model"}
"""Colour terminals that exist only when a taught appearance model is given."""
PRIORS = {"CP": "centre prior: a Gaussian at the frame's centre, sigma a sixth of each side"}
"""Integration terminals offered only when a config asks for them (``gp.centre_prior``)."""
CONSPICUITY_MAPS = {
    "CM_I": "intensity conspicuity map",
    "CM_O": "orientation conspicuity map",
    "CM_C": "colour conspicuity map",
    "CM_S": "shape conspicuity map",
}
ORIENTATION_DERIVATIVES = ("Dx", "Dy", "Dxx", "Dyy", "Dxy", "G1", "G2")
INTEGRATION_DERIVATIVES = ("Dx", "Dy", "Dxx", "Dyy", "Dxy")

for _base, _summary in {**COLOUR_CHANNELS, **OPPONENTS, **APPEARANCE, **CONSPICUITY_MAPS, **PRIORS}.items():
    declare_terminal(_base, _summary)
for _base in COLOUR_CHANNELS:
    for _derivative in ORIENTATION_DERIVATIVES:
        declare_terminal(_base, "", _derivative)
for _base in CONSPICUITY_MAPS:
    for _derivative in INTEGRATION_DERIVATIVES:
        declare_terminal(_base, "", _derivative)
