"""jaxtex: differentiable texture mapping and image warping in JAX.

Conventions (docs/conventions.md): points are (x, y) = (column, row) in pixels
with pixel centres on the integers; texture coordinates uv ∈ [0, 1]² with
x = u·W − ½; images are channels-last (H, W, C); homographies are 3×3,
column-vector, named `dst_from_src`, and oriented.
"""

from ._alignment import AlignmentFit as AlignmentFit
from ._alignment import align_images as align_images
from ._camera import PinholeCamera as PinholeCamera
from ._camera import plane_homography as plane_homography
from ._colour import linear_to_srgb as linear_to_srgb
from ._colour import srgb_to_linear as srgb_to_linear
from ._coords import pixel_to_uv as pixel_to_uv
from ._coords import uv_to_pixel as uv_to_pixel
from ._displacement import displace as displace
from ._displacement import displaced_normal as displaced_normal
from ._displacement import displaced_point as displaced_point
from ._displacement import intersect_displaced as intersect_displaced
from ._envmap import cube_face_uv as cube_face_uv
from ._envmap import cube_from_function as cube_from_function
from ._envmap import latlong_uv as latlong_uv
from ._envmap import reflect as reflect
from ._envmap import sample_cube as sample_cube
from ._envmap import sample_latlong as sample_latlong
from ._envmap import sample_spheremap as sample_spheremap
from ._envmap import spheremap_uv as spheremap_uv
from ._ewa import ewa_tap_count as ewa_tap_count
from ._filters import EWA as EWA
from ._filters import AbstractFilter as AbstractFilter
from ._filters import Anisotropic as Anisotropic
from ._filters import Bicubic as Bicubic
from ._filters import Bilinear as Bilinear
from ._filters import Nearest as Nearest
from ._filters import NearestMipmap as NearestMipmap
from ._filters import Trilinear as Trilinear
from ._filters import sample_mipmap as sample_mipmap
from ._fit import HomographyFit as HomographyFit
from ._fit import fit_homography as fit_homography
from ._fit_result import FitResult as FitResult
from ._footprint import mip_level as mip_level
from ._footprint import uv_jacobian as uv_jacobian
from ._images import add_channel_axis as add_channel_axis
from ._images import channels_first as channels_first
from ._images import channels_last as channels_last
from ._images import image_to_float as image_to_float
from ._images import image_to_uint as image_to_uint
from ._images import squeeze_channel_axis as squeeze_channel_axis
from ._interop import from_kornia_normalized as from_kornia_normalized
from ._interop import from_opencv_warp as from_opencv_warp
from ._interop import opencv_dsize as opencv_dsize
from ._interop import shape_from_opencv_dsize as shape_from_opencv_dsize
from ._interop import to_kornia_normalized as to_kornia_normalized
from ._interop import to_opencv_warp as to_opencv_warp
from ._interop import to_skimage_warp as to_skimage_warp
from ._mipmap import MipMap as MipMap
from ._mipmap import build_mipmap as build_mipmap
from ._projective import apply_homography as apply_homography
from ._projective import homography_from_points as homography_from_points
from ._projective import homography_jacobian as homography_jacobian
from ._projective import invert_homography as invert_homography
from ._projective import normalize_homography as normalize_homography
from ._projective import orient_homography as orient_homography
from ._projective import quad_is_valid as quad_is_valid
from ._projective import quad_to_quad as quad_to_quad
from ._projective import quad_to_square as quad_to_square
from ._projective import square_to_quad as square_to_quad
from ._sampling import remap as remap
from ._sampling import sample as sample
from ._scene import DirectionalLight as DirectionalLight
from ._scene import Material as Material
from ._scene import PointLight as PointLight
from ._scene import Scene as Scene
from ._scene import SceneObject as SceneObject
from ._scene import render as render
from ._scene import render_pixel as render_pixel
from ._shading import bump_normal as bump_normal
from ._shading import height_gradient as height_gradient
from ._shading import phong as phong
from ._surface_fit import PoseFit as PoseFit
from ._surface_fit import fit_camera_pose as fit_camera_pose
from ._surface_fit import fit_cylinder as fit_cylinder
from ._surface_fit import fit_sphere as fit_sphere
from ._surfaces import AbstractSurface as AbstractSurface
from ._surfaces import Cylinder as Cylinder
from ._surfaces import Plane as Plane
from ._surfaces import Sphere as Sphere
from ._twopart import o_map as o_map
from ._warp import warp_backward as warp_backward
from ._warp import warp_forward as warp_forward

__version__ = "0.1.0"
