"""What another library's option word means in jaxtex, for the error that refuses it.

A user coming from NumPy, SciPy, OpenCV, scikit-image, kornia or OpenGL
writes that library's word for a wrap mode or a filter. The same word means
different things in different libraries (NumPy's `reflect` repeats no edge
texel, SciPy's `reflect` does; kornia's `padding_mode="border"` is jaxtex's
`clamp`), so each hint says, per library, which jaxtex name it is — or that
jaxtex has none. Hints are looked up only for a refused value, so a valid
jaxtex name never gets one.

Conventions of the jaxtex wraps, for texels a b c d:
`clamp` … a a | a b c d | d d …, `repeat` … c d | a b c d | a b …,
`mirror` … b a | a b c d | d c … (the edge texel repeated), `border` the
border value outside.
"""

_NO_EDGE_REPEAT = (
    "the reflection that does not repeat the edge texel (… c b | a b c d | c b …) has no jaxtex wrap; "
    "the nearest is 'mirror', which does (… b a | a b c d | d c …)"
)

# option name → refused value → hint
FOREIGN_NAMES: dict[str, dict[object, str]] = {
    "wrap": {
        "edge": "NumPy's pad mode 'edge' is jaxtex's wrap='clamp'",
        "nearest": "SciPy's mode 'nearest' is jaxtex's wrap='clamp'",
        "replicate": "OpenCV's BORDER_REPLICATE is jaxtex's wrap='clamp'",
        "clamp_to_edge": "OpenGL's CLAMP_TO_EDGE is jaxtex's wrap='clamp'",
        "wrap": "NumPy's and SciPy's mode 'wrap' (OpenCV's BORDER_WRAP) is jaxtex's wrap='repeat'",
        "grid-wrap": "SciPy's mode 'grid-wrap' is jaxtex's wrap='repeat'",
        "symmetric": "NumPy's pad mode 'symmetric' is jaxtex's wrap='mirror'",
        "reflect": (
            "SciPy's mode 'reflect' and OpenCV's BORDER_REFLECT are jaxtex's wrap='mirror'; NumPy's pad mode "
            f"'reflect' is another: {_NO_EDGE_REPEAT}"
        ),
        "reflection": "kornia's padding_mode='reflection' is jaxtex's wrap='mirror'",
        "mirrored_repeat": "OpenGL's MIRRORED_REPEAT is jaxtex's wrap='mirror' (SciPy's mode 'mirror', which "
        f"is NumPy's 'reflect', is not: {_NO_EDGE_REPEAT})",
        "mirror_repeat": "OpenGL's MIRRORED_REPEAT is jaxtex's wrap='mirror'",
        "reflect_101": f"OpenCV's BORDER_REFLECT_101 (BORDER_DEFAULT): {_NO_EDGE_REPEAT}",
        "constant": (
            "NumPy's and SciPy's mode 'constant' (OpenCV's BORDER_CONSTANT) is jaxtex's wrap='border', "
            "with the value as `border=`"
        ),
        "grid-constant": "SciPy's mode 'grid-constant' is jaxtex's wrap='border', the value as `border=`",
        "zeros": "kornia's padding_mode='zeros' is jaxtex's wrap='border' with border=0",
        "clamp_to_border": "OpenGL's CLAMP_TO_BORDER is jaxtex's wrap='border'",
        # OpenCV's border constants, passed as their integer values.
        0: "OpenCV's BORDER_CONSTANT (0) is jaxtex's wrap='border', with the value as `border=`",
        1: "OpenCV's BORDER_REPLICATE (1) is jaxtex's wrap='clamp'",
        2: "OpenCV's BORDER_REFLECT (2) is jaxtex's wrap='mirror'",
        3: "OpenCV's BORDER_WRAP (3) is jaxtex's wrap='repeat'",
        4: f"OpenCV's BORDER_REFLECT_101 (4, BORDER_DEFAULT): {_NO_EDGE_REPEAT}",
    },
    "filter": {
        "linear": "OpenCV's INTER_LINEAR and PyTorch's mode 'linear' are jaxtex's filter='bilinear'",
        "cubic": "OpenCV's INTER_CUBIC is filter='bicubic' (jaxtex uses Keys a = −½, OpenCV a = −¾)",
        "area": (
            "OpenCV's INTER_AREA averages the source pixels a destination pixel covers: "
            "jaxtex's MIP filters ('trilinear', 'anisotropic', 'ewa') or `supersample=` do that"
        ),
        "lanczos": "jaxtex has no Lanczos filter; 'bicubic' is its sharpest interpolating filter",
        "mipmap": "a MIP-mapped lookup is filter='trilinear' (or 'nearest_mipmap')",
        "linear_mipmap_linear": "OpenGL's LINEAR_MIPMAP_LINEAR is filter='trilinear'",
        "linear_mipmap_nearest": "OpenGL's LINEAR_MIPMAP_NEAREST is filter='nearest_mipmap'",
        "nearest_mipmap_nearest": (
            "OpenGL's NEAREST_MIPMAP_NEAREST has no jaxtex filter; 'nearest_mipmap' is its bilinear version"
        ),
        "elliptical": "the elliptical weighted average is filter='ewa'",
        # Integer codes: OpenCV's INTER_* and scikit-image's spline `order` differ.
        0: "OpenCV's INTER_NEAREST and scikit-image's order=0 are filter='nearest'",
        1: "OpenCV's INTER_LINEAR and scikit-image's order=1 are filter='bilinear'",
        2: (
            "OpenCV's INTER_CUBIC (2) is filter='bicubic'; scikit-image's order=2 (biquadratic) has no "
            "jaxtex filter"
        ),
        3: (
            "scikit-image's order=3 is filter='bicubic'; OpenCV's INTER_AREA (3) is what the MIP filters "
            "('trilinear', 'anisotropic', 'ewa') or `supersample=` do"
        ),
    },
}


def hint(option: str, value) -> str | None:
    """The hint for a refused `value` of `option`, or None."""
    if isinstance(value, bool):
        return None
    key = value.lower() if isinstance(value, str) else value
    try:
        return FOREIGN_NAMES.get(option, {}).get(key)
    except TypeError:  # an unhashable value: no word of another library
        return None
