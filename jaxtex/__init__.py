"""jaxtex: differentiable texture mapping and image warping in JAX.

Conventions (docs/conventions.md): points are (x, y) = (column, row) in pixels
with pixel centres on the integers; texture coordinates uv ∈ [0, 1]² with
x = u·W − ½; images are channels-last (H, W, C); homographies are 3×3,
column-vector, named `dst_from_src`, and oriented.
"""

from ._camera import PinholeCamera as PinholeCamera
from ._colour import linear_to_srgb as linear_to_srgb, srgb_to_linear as srgb_to_linear
from ._coords import pixel_to_uv as pixel_to_uv, uv_to_pixel as uv_to_pixel
from ._displacement import (
    displace as displace,
    displaced_normal as displaced_normal,
    displaced_point as displaced_point,
    intersect_displaced as intersect_displaced,
)
from ._envmap import (
    cube_face_uv as cube_face_uv,
    cube_from_function as cube_from_function,
    latlong_uv as latlong_uv,
    reflect as reflect,
    sample_cube as sample_cube,
    sample_latlong as sample_latlong,
    sample_spheremap as sample_spheremap,
    spheremap_uv as spheremap_uv,
)
from ._fit import (
    AlignmentFit as AlignmentFit,
    HomographyFit as HomographyFit,
    align_images as align_images,
    fit_homography as fit_homography,
)
from ._ewa import ewa_tap_count as ewa_tap_count
from ._filters import (
    EWA as EWA,
    AbstractFilter as AbstractFilter,
    Anisotropic as Anisotropic,
    Bicubic as Bicubic,
    Bilinear as Bilinear,
    Nearest as Nearest,
    NearestMipmap as NearestMipmap,
    Trilinear as Trilinear,
    sample_mipmap as sample_mipmap,
)
from ._footprint import mip_level as mip_level, uv_jacobian as uv_jacobian
from ._mipmap import MipMap as MipMap, build_mipmap as build_mipmap
from ._projective import (
    apply_homography as apply_homography,
    homography_from_points as homography_from_points,
    homography_jacobian as homography_jacobian,
    invert_homography as invert_homography,
    normalize_homography as normalize_homography,
    orient_homography as orient_homography,
    quad_is_valid as quad_is_valid,
    quad_to_quad as quad_to_quad,
    quad_to_square as quad_to_square,
    square_to_quad as square_to_quad,
)
from ._sampling import remap as remap, sample as sample
from ._scene import (
    DirectionalLight as DirectionalLight,
    Material as Material,
    PointLight as PointLight,
    Scene as Scene,
    SceneObject as SceneObject,
    render as render,
    render_pixel as render_pixel,
)
from ._shading import bump_normal as bump_normal, height_gradient as height_gradient, phong as phong
from ._surface_fit import (
    PoseFit as PoseFit,
    fit_camera_pose as fit_camera_pose,
    fit_cylinder as fit_cylinder,
    fit_sphere as fit_sphere,
)
from ._surfaces import (
    AbstractSurface as AbstractSurface,
    Cylinder as Cylinder,
    Plane as Plane,
    Sphere as Sphere,
)
from ._twopart import o_map as o_map
from ._warp import warp_backward as warp_backward, warp_forward as warp_forward

__version__ = "0.1.0"
