"""Another library's word for a wrap mode or a filter is refused with what it is in jaxtex.

The refusals are trace-time checks, so these tests compile nothing.
"""

import warnings

import jax
import jax.numpy as jnp
import pytest

import jaxtex
from jaxtex._hints import FOREIGN_NAMES  # a documented internal: the table of hints

IMAGE = jnp.ones((4, 5, 1))
JAXTEX_WRAPS = ("clamp", "border", "repeat", "mirror")
JAXTEX_FILTERS = ("nearest", "bilinear", "bicubic", "nearest_mipmap", "trilinear", "anisotropic", "ewa")


def refusal(call) -> str:
    with pytest.raises(ValueError) as info:
        call()
    return str(info.value)


def wrap_refusal(wrap):
    return refusal(lambda: jaxtex.sample(IMAGE, jnp.zeros(2), wrap=wrap))


def filter_refusal(filter):
    return refusal(lambda: jaxtex.warp_backward(IMAGE, jnp.eye(3), (4, 5), filter=filter))


def test_no_hint_is_written_for_a_jaxtex_name():
    # A hint is only looked up for a refused value; a table entry for a valid
    # name would be dead, and a sign of a mix-up.
    assert not set(FOREIGN_NAMES["wrap"]) & set(JAXTEX_WRAPS)
    assert not set(FOREIGN_NAMES["filter"]) & set(JAXTEX_FILTERS)


@pytest.mark.parametrize("word", list(FOREIGN_NAMES["wrap"]))
def test_every_foreign_wrap_word_gets_its_hint(word):
    message = wrap_refusal(word)
    assert f"Unknown wrap={word!r}" in message and FOREIGN_NAMES["wrap"][word] in message, message


@pytest.mark.parametrize("word", list(FOREIGN_NAMES["filter"]))
def test_every_foreign_filter_word_gets_its_hint(word):
    message = filter_refusal(word)
    assert f"Unknown filter={word!r}" in message and FOREIGN_NAMES["filter"][word] in message, message


def test_the_same_word_is_told_apart_per_library():
    reflect = wrap_refusal("reflect")
    # SciPy's reflect repeats the edge texel (jaxtex's mirror); NumPy's does not (no jaxtex wrap).
    assert "SciPy's mode 'reflect'" in reflect and "wrap='mirror'" in reflect
    assert "NumPy's pad mode 'reflect' is another" in reflect and "has no jaxtex wrap" in reflect
    assert "wrap='mirror'" in wrap_refusal("symmetric")
    assert "wrap='repeat'" in wrap_refusal("wrap")
    assert "wrap='border'" in wrap_refusal("constant")
    assert "wrap='border' with border=0" in wrap_refusal("zeros")  # kornia's padding_mode
    # OpenCV's constants by value; 3 means different filters in OpenCV and scikit-image.
    assert "BORDER_REPLICATE (1) is jaxtex's wrap='clamp'" in wrap_refusal(1)
    three = filter_refusal(3)
    assert "scikit-image's order=3 is filter='bicubic'" in three and "INTER_AREA (3)" in three
    assert "filter='bilinear'" in filter_refusal("linear")


def test_valid_names_and_other_mistakes_get_no_hint():
    for wrap in JAXTEX_WRAPS:
        jaxtex.sample(IMAGE, jnp.zeros(2), wrap=wrap)  # accepted
    assert wrap_refusal("Clamp").endswith("(Names are lower case: 'clamp'.)")
    # A mistake that is nobody's word: only the supported values.
    assert wrap_refusal("sideways").endswith("supported: 'clamp', 'border', 'repeat', 'mirror'.")
    assert filter_refusal(True).endswith("'anisotropic', 'ewa'.")  # a bool is not OpenCV's 1


# --- images: empty, channels-first, integer -------------------------------------------------------


def test_an_empty_image_is_refused_naming_it():
    for shape in [(0, 0, 3), (0, 10, 3), (4, 5, 0)]:
        for call in (
            lambda image: jaxtex.warp_backward(image, jnp.eye(3), (4, 4)),
            lambda image: jaxtex.warp_backward(image, jnp.eye(3), (4, 4), filter="trilinear"),
            lambda image: jaxtex.build_mipmap(image),
            lambda image: jaxtex.sample(image, jnp.zeros(2)),
        ):
            with pytest.raises(ValueError, match=r"is empty: shape \(") as info:
                call(jnp.zeros(shape))
            assert "`image`" in str(info.value) or "`texture`" in str(info.value), str(info.value)


def test_a_channels_first_image_gets_a_warning_with_the_fix():
    for shape in [(3, 8, 8), (3, 8, 12), (1, 6, 9), (4, 5, 5)]:
        hint = r"looks channels-first.*jaxtex\.channels_last\(image\).*jnp\.moveaxis\(image, 0, -1\)"
        with pytest.warns(UserWarning, match=hint):
            jax.eval_shape(lambda image: jaxtex.warp_backward(image, jnp.eye(3), (4, 4)), jnp.zeros(shape))
    # Channels-last shapes, and the ambiguous (4, 256, 16) texture, stay silent.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for shape in [(8, 8, 3), (3, 8, 1), (4, 256, 16), (3, 3, 3), (64, 64, 4), (1, 1, 2), (1, 2, 2)]:
            jax.eval_shape(lambda image: jaxtex.warp_backward(image, jnp.eye(3), (4, 4)), jnp.zeros(shape))


def test_an_integer_image_is_refused_naming_it():
    with pytest.raises(TypeError, match=r"^`image`: expected floating-point arrays, got dtype uint8"):
        jaxtex.warp_backward(jnp.zeros((4, 4, 3), jnp.uint8), jnp.eye(3), (4, 4))
