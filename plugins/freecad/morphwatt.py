"""morphwatt through ctypes: a thin Python wrapper over the C ABI of libmorphwatt.

Nothing here computes geometry or energy; every result comes from the Rust
library (include/morphwatt.h). This module only declares the C prototypes,
converts Python sequences to C buffers and back, turns a failing status into a
:class:`MorphwattError` carrying ``mw_last_error()``, and frees library handles
deterministically (``with`` blocks or ``close()``; ``__del__`` as a safety net).

It does not need FreeCAD: ``morphwatt_freecad`` adds the FreeCAD glue.

Units are the library's: lengths in the mesh's units (millimetres for slicing
and energy; the rig's units, e.g. metres, for posing and grasp spaces), angles in
radians, temperatures in kelvin, times in seconds, energies in joules.

Finding the library, in order:

1. the environment variable ``MORPHWATT_LIB`` (path of ``libmorphwatt.so``);
   when set it must exist, nothing else is tried;
2. ``libmorphwatt.so`` beside this file (and beside any extra directory passed
   to :func:`load_library`, e.g. the macro's folder);
3. the system library path (``ctypes.util.find_library("morphwatt")``, then a
   plain ``dlopen("libmorphwatt.so")``).

Example::

    import morphwatt as mw
    with mw.Mesh.load("part.stl") as m:
        print(m.measure()["volume"])            # mm^3
"""

import array
import ctypes
import ctypes.util
import math
import numbers
import operator
import os
import struct
import sys
import zlib

__all__ = [
    "ABI_VERSION", "MorphwattError", "LibraryNotFoundError", "AbiMismatchError",
    "load_library", "library", "add_search_dir", "version",
    "Mesh", "Rig", "Poser", "GraspSpace", "Slices", "LayerMask", "EnergyEstimate",
    "MorphSettings", "PrintSettings", "InfillSettings",
    "slice_mesh", "material_lookup", "printer_lookup", "print_settings_default",
    "estimate_energy",
]

#: The C ABI version this module was written for (MW_ABI_VERSION of morphwatt.h).
ABI_VERSION = 1

if sys.platform == "darwin":
    LIB_NAME = "libmorphwatt.dylib"
elif os.name == "nt":
    LIB_NAME = "morphwatt.dll"
else:
    LIB_NAME = "libmorphwatt.so"

# MwStatus codes (morphwatt.h).
MW_OK = 0
STATUS_NAMES = {
    1: "MW_ERR_NULL_POINTER", 2: "MW_ERR_INVALID_ARGUMENT", 3: "MW_ERR_BUFFER_TOO_SMALL",
    4: "MW_ERR_IO", 5: "MW_ERR_PARSE", 6: "MW_ERR_UNSUPPORTED_FORMAT", 7: "MW_ERR_NON_FINITE",
    8: "MW_ERR_INDEX_OUT_OF_RANGE", 9: "MW_ERR_INVALID_MESH", 10: "MW_ERR_INTERNAL",
    11: "MW_ERR_SINGULAR", 12: "MW_ERR_DEVICE",
}
MW_ERR_BUFFER_TOO_SMALL = 3

# Constants of morphwatt.h used here.
MW_LOAD_KEEP_VERTICES = 1
MW_BUFFERS_WELD = 2
MW_LIMITS_CLAMP = 0
MW_LIMITS_ERROR = 1
MW_HEIGHTS_UNIFORM = 0
MW_HEIGHTS_ADAPTIVE = 1
MW_FORMAT_AUTO, MW_FORMAT_STL, MW_FORMAT_STL_ASCII, MW_FORMAT_OBJ, MW_FORMAT_OFF = range(5)
MW_MORPH_LAPLACIAN, MW_MORPH_ARAP = 0, 1
MW_WEIGHTS_UNIFORM, MW_WEIGHTS_COTAN, MW_WEIGHTS_GAUSS = 0, 1, 2
MW_INFILL_LINES, MW_INFILL_GRID, MW_INFILL_TRIANGLES, MW_INFILL_TRIHEXAGON = 0, 1, 2, 3
MW_MASK_FRAME_MODEL, MW_MASK_FRAME_LAYER = 0, 1
MW_MASK_COVERAGE, MW_MASK_BINARY = 0, 1
#: mw_slices_mask's resolution limit (pixels per side).
MASK_MAX_RESOLUTION = 16384


class MorphwattError(Exception):
    """A failed morphwatt call. ``status`` is the MwStatus code (0 when the error
    is not from a call, e.g. loading the library), ``message`` the library's text."""

    def __init__(self, message, status=0, function=None):
        self.status = status
        self.function = function
        self.message = message
        if function:
            name = STATUS_NAMES.get(status, "status %d" % status)
            text = "%s failed (%s): %s" % (function, name, message)
        else:
            text = message
        super().__init__(text)


class LibraryNotFoundError(MorphwattError):
    """libmorphwatt could not be found or opened; the message lists where it looked."""


class AbiMismatchError(MorphwattError):
    """The library speaks another C ABI version than this module."""


# ---------------------------------------------------------------------------
# Structures: field order and types exactly as in morphwatt.h.

c_double, c_uint32, c_size_t, c_bool, c_int64 = (
    ctypes.c_double, ctypes.c_uint32, ctypes.c_size_t, ctypes.c_bool, ctypes.c_int64)


def _d(n):
    return c_double * n


class _Struct(ctypes.Structure):
    def to_dict(self):
        """The fields as a plain dict (arrays as lists, nested structs as dicts)."""
        return {name: _plain(getattr(self, name)) for name, _ in self._fields_}

    def __repr__(self):
        return "%s(%s)" % (type(self).__name__, self.to_dict())


def _plain(v):
    if isinstance(v, _Struct):
        return v.to_dict()
    if isinstance(v, ctypes.Array):
        return [_plain(x) for x in v]
    return v


class Material(_Struct):
    """MwMaterial: kg/m^3, J/(kg K), K, J/kg."""
    _fields_ = [("density_kg_m3", c_double), ("specific_heat_j_kg_k", c_double),
                ("melt_temp_k", c_double), ("latent_heat_j_kg", c_double),
                ("glass_transition_k", c_double), ("nozzle_temp_k", c_double),
                ("bed_temp_k", c_double)]


class Heater(_Struct):
    """MwHeater: W, J/K, W/K."""
    _fields_ = [("max_power_w", c_double), ("heat_capacity_j_k", c_double), ("loss_w_k", c_double)]


class Printer(_Struct):
    """MwPrinter: power model (W) and motion limits (mm/s, mm/s^2), axes X Y Z E."""
    _fields_ = [("kinematics", c_uint32), ("enclosed", c_uint32), ("bed_size_mm", _d(2)),
                ("bed", Heater), ("hot_end", Heater), ("electronics_w", c_double),
                ("motors_hold_w", c_double), ("motion_w", c_double), ("part_fan_w", c_double),
                ("psu_efficiency", c_double), ("max_feedrate_mm_s", _d(4)),
                ("max_accel_mm_s2", _d(4)), ("accel_print_mm_s2", c_double),
                ("accel_retract_mm_s2", c_double), ("accel_travel_mm_s2", c_double),
                ("jerk_mm_s", _d(4))]


class InfillSettings(_Struct):
    """MwInfillSettings: pattern (MW_INFILL_*), density fraction in (0, 1],
    angle (degrees), line width (mm), perimeters."""
    _fields_ = [("pattern", c_uint32), ("density", c_double), ("angle_deg", c_double),
                ("line_width", c_double), ("perimeters", c_size_t)]


class PrintSettings(_Struct):
    """MwPrintSettings: mm, mm/s, K, K/mm, s. Start from :func:`print_settings_default`."""
    _fields_ = [("layer_height_mm", c_double), ("speed_mm_s", c_double),
                ("travel_speed_mm_s", c_double), ("nozzle_temp_k", c_double),
                ("temp_gradient_k_mm", c_double), ("bed_temp_k", c_double),
                ("ambient_k", c_double), ("filament_diameter_mm", c_double),
                ("min_layer_time_s", c_double), ("price_per_kwh", c_double),
                ("infill", InfillSettings), ("supports", c_uint32),
                ("support_angle_deg", c_double)]


class Breakdown(_Struct):
    """MwBreakdown: J at the wall per line; ``total`` is the sum."""
    _fields_ = [(n, c_double) for n in
                ("melting", "heat_up", "bed", "hot_end", "heaters", "motion", "idle", "total")]


class EnergySummary(_Struct):
    """MwEnergySummary: s, mm, mm^3, g, J, kWh, W."""
    _fields_ = [("time_s", c_double), ("heat_up_s", c_double), ("print_time_s", c_double),
                ("eq28_time_s", c_double), ("extrusion_mm", c_double), ("filament_mm", c_double),
                ("volume_mm3", c_double), ("mass_g", c_double), ("eq27_melting_j", c_double),
                ("energy_kwh", c_double), ("cost", c_double), ("mean_power_w", c_double),
                ("layers", c_size_t), ("support_columns", c_size_t), ("energy", Breakdown)]


class EnergyLayer(_Struct):
    """MwEnergyLayer: mm, K, mm^3, s, J."""
    _fields_ = [("z", c_double), ("thickness", c_double), ("nozzle_temp_k", c_double),
                ("extrusion_mm", c_double), ("travel_mm", c_double), ("volume_mm3", c_double),
                ("filament_mm", c_double), ("time_s", c_double), ("turning_points", c_size_t),
                ("energy", Breakdown)]


class Validation(_Struct):
    """MwValidation: counts and flags of a mesh."""
    _fields_ = [(n, c_size_t) for n in
                ("vertices", "faces", "non_finite_vertices", "out_of_range_indices",
                 "repeated_index_faces", "degenerate_faces", "unreferenced_vertices", "edges",
                 "boundary_edges", "non_manifold_edges", "non_manifold_vertices",
                 "inconsistent_edges", "components")] + [
        ("euler_characteristic", c_int64), ("signed_volume", c_double),
        ("watertight", c_bool), ("manifold", c_bool), ("consistently_oriented", c_bool),
        ("inward", c_bool)]


class Measures(_Struct):
    """MwMeasures: lengths in mesh units, areas units^2, volumes units^3."""
    _fields_ = [("area", c_double), ("volume", c_double), ("centroid", _d(3)),
                ("centroid_is_volumetric", c_bool), ("aabb_min", _d(3)), ("aabb_max", _d(3)),
                ("diagonal", c_double), ("obb_center", _d(3)), ("obb_axes", _d(9)),
                ("obb_extents", _d(3)), ("obb_volume", c_double), ("cog_ratio", _d(3)),
                ("extent_ratio", _d(3))]


class MorphSettings(_Struct):
    """MwMorphSettings: method (MW_MORPH_*), weights (MW_WEIGHTS_*), soft weight,
    iterations, tolerance. Start from :meth:`MorphSettings.default`."""
    _fields_ = [("method", c_uint32), ("weights", c_uint32), ("soft_weight", c_double),
                ("iterations", c_uint32), ("tolerance", c_double)]

    @classmethod
    def default(cls):
        """mw_morph_settings_default: ARAP, cotangent, hard handles, 10 iterations, tolerance 0."""
        s = cls()
        library()._check("mw_morph_settings_default", library().mw_morph_settings_default(ctypes.byref(s)))
        return s


class Ellipsoid(_Struct):
    """MwEllipsoid: centre (units), matrix A (units^-2, row-major), semi-axes
    (units, descending), rotation (row-major, columns = axes), angles (rad), volume."""
    _fields_ = [("center", _d(3)), ("matrix", _d(9)), ("semi_axes", _d(3)),
                ("rotation", _d(9)), ("angles", _d(3)), ("volume", c_double)]


class PoseReport(_Struct):
    """MwPoseReport: counts, iterations, energy, volumes (units^3), solve time (s)."""
    _fields_ = [("clamped", c_size_t), ("bound", c_size_t), ("fixed", c_size_t),
                ("free", c_size_t), ("iterations", c_uint32), ("energy", c_double),
                ("volume_before", c_double), ("volume_after", c_double), ("solve_s", c_double)]


class GraspSpaceSummary(_Struct):
    """MwGraspSpaceSummary: hull centroid (units), area (units^2), volume (units^3), sizes."""
    _fields_ = [("centroid", _d(3)), ("area", c_double), ("volume", c_double),
                ("ellipsoids", c_size_t), ("poses", c_size_t), ("hull_vertices", c_size_t),
                ("hull_faces", c_size_t)]


class Fit(_Struct):
    """MwFit: points inside the grasp space."""
    _fields_ = [("inside", c_size_t), ("total", c_size_t), ("fraction", c_double),
                ("max_outside", c_double)]


class SliceSettings(_Struct):
    """MwSliceSettings: heights (MW_HEIGHTS_*), lengths in mesh units."""
    _fields_ = [("heights", c_uint32), ("layer_height", c_double), ("min_height", c_double),
                ("max_height", c_double), ("cusp", c_double)]


class SlicesSummary(_Struct):
    """MwSlicesSummary: counts, z range and XY box (mesh units)."""
    _fields_ = [("layers", c_size_t), ("loops", c_size_t), ("open_chains", c_size_t),
                ("zmin", c_double), ("zmax", c_double), ("xy_min", _d(2)), ("xy_max", _d(2))]


class LayerInfo(_Struct):
    """MwLayerInfo: plane height and thickness (units), h_n, signed area (units^2), counts."""
    _fields_ = [("z", c_double), ("thickness", c_double), ("h_n", c_double), ("area", c_double),
                ("loops", c_size_t), ("holes", c_size_t), ("open_chains", c_size_t),
                ("points", c_size_t)]


class MaskFrame(_Struct):
    """MwMaskFrame: lower-left corner (x0, y0) of the square mask frame and the
    pixel side p (mesh units, mm for printing)."""
    _fields_ = [("origin", _d(2)), ("pixel", c_double)]


class LoopInfo(_Struct):
    """MwLoopInfo: point count, signed area (units^2), nesting depth."""
    _fields_ = [("points", c_size_t), ("area", c_double), ("depth", c_size_t)]


# ---------------------------------------------------------------------------
# Loading.

_P = ctypes.c_void_p
_PP = ctypes.POINTER(ctypes.c_void_p)
_str = ctypes.c_char_p
_pd = ctypes.POINTER(c_double)
_pu32 = ctypes.POINTER(c_uint32)
_psz = ctypes.POINTER(c_size_t)
_pf = ctypes.POINTER(ctypes.c_float)


def _ptr(t):
    return ctypes.POINTER(t)


# name: (restype, argtypes). Status-returning calls have restype c_uint32.
_S = c_uint32
_PROTOTYPES = {
    "mw_version": (_str, []),
    "mw_abi_version": (c_uint32, []),
    "mw_last_error": (_str, []),
    # mesh
    "mw_mesh_load": (_S, [_str, c_uint32, _PP]),
    "mw_mesh_from_buffers": (_S, [_pd, c_size_t, _pu32, c_size_t, c_uint32, _PP]),
    "mw_mesh_vertex_count": (_S, [_P, _psz]),
    "mw_mesh_face_count": (_S, [_P, _psz]),
    "mw_mesh_copy_vertices": (_S, [_P, _pd, c_size_t, _psz]),
    "mw_mesh_copy_faces": (_S, [_P, _pu32, c_size_t, _psz]),
    "mw_mesh_validate": (_S, [_P, _ptr(Validation)]),
    "mw_mesh_measure": (_S, [_P, _ptr(Measures)]),
    "mw_mesh_save": (_S, [_P, _str, c_uint32]),
    "mw_mesh_free": (None, [_P]),
    "mw_morph_settings_default": (_S, [_ptr(MorphSettings)]),
    # rig and posing
    "mw_rig_load": (_S, [_str, _PP]),
    "mw_rig_dof": (_S, [_P, _psz]),
    "mw_rig_joint_name": (_str, [_P, c_size_t]),
    "mw_rig_limits": (_S, [_P, _pd, c_size_t]),
    "mw_rig_preset_count": (_S, [_P, _psz]),
    "mw_rig_preset_name": (_str, [_P, c_size_t]),
    "mw_rig_preset": (_S, [_P, _str, c_double, _pd, c_size_t]),
    "mw_rig_free": (None, [_P]),
    "mw_poser_new": (_S, [_P, _P, _ptr(MorphSettings), _PP]),
    "mw_poser_pose": (_S, [_P, _pd, c_size_t, c_uint32, _PP, _ptr(PoseReport)]),
    "mw_poser_free": (None, [_P]),
    # grasp space
    "mw_grasp_space": (_S, [_P, _P, _str, c_size_t, c_double, c_bool, _PP]),
    "mw_grasp_space_summary": (_S, [_P, _ptr(GraspSpaceSummary)]),
    "mw_grasp_space_ellipsoid": (_S, [_P, c_size_t, _ptr(Ellipsoid), _psz, _ptr(c_int64)]),
    "mw_grasp_space_hull": (_S, [_P, _PP]),
    "mw_grasp_space_fit": (_S, [_P, _pd, c_size_t, _ptr(Fit)]),
    "mw_grasp_space_free": (None, [_P]),
    # slicing
    "mw_slice": (_S, [_P, _ptr(SliceSettings), _PP]),
    "mw_slices_summary": (_S, [_P, _ptr(SlicesSummary)]),
    "mw_slices_layer": (_S, [_P, c_size_t, _ptr(LayerInfo)]),
    "mw_slices_loop": (_S, [_P, c_size_t, c_size_t, _ptr(LoopInfo), _pd, c_size_t, _psz]),
    "mw_slices_mask": (_S, [_P, c_size_t, c_size_t, c_uint32, c_uint32, _pf, c_size_t, _psz,
                            _ptr(MaskFrame)]),
    "mw_slices_free": (None, [_P]),
    # energy
    "mw_material_lookup": (_S, [_str, _ptr(Material)]),
    "mw_printer_lookup": (_S, [_str, _ptr(Printer)]),
    "mw_print_settings_default": (_S, [_str, _ptr(PrintSettings)]),
    "mw_energy_estimate": (_S, [_P, _str, _str, _ptr(PrintSettings), _PP]),
    "mw_energy_summary": (_S, [_P, _ptr(EnergySummary)]),
    "mw_energy_layer": (_S, [_P, c_size_t, _ptr(EnergyLayer)]),
    "mw_energy_free": (None, [_P]),
}


class Library:
    """An opened libmorphwatt with every prototype declared. ``path`` is where it
    was found. Use :func:`library` for the shared instance."""

    def __init__(self, cdll, path):
        self.path = path
        self._cdll = cdll
        try:
            abi_fn = cdll.mw_abi_version
        except AttributeError:
            raise AbiMismatchError(
                "%s is not a morphwatt library: it has no mw_abi_version(). Point "
                "MORPHWATT_LIB at libmorphwatt.so (built by `cargo build --release` in "
                "target/release/)" % path) from None
        abi_fn.restype, abi_fn.argtypes = c_uint32, []
        abi = abi_fn()
        if abi != ABI_VERSION:
            raise AbiMismatchError(
                "%s has C ABI version %d, but this morphwatt.py was written for version %d; "
                "install the morphwatt.py that came with that library (or a library of ABI "
                "version %d)" % (path, abi, ABI_VERSION, ABI_VERSION))
        for name, (res, args) in _PROTOTYPES.items():
            try:
                fn = getattr(cdll, name)
            except AttributeError:
                raise AbiMismatchError("%s lacks %s(): not a morphwatt library of ABI version %d"
                                       % (path, name, ABI_VERSION)) from None
            fn.restype, fn.argtypes = res, args
            setattr(self, name, fn)

    def _check(self, function, status):
        if status != MW_OK:
            raise MorphwattError(self.last_error(), status, function)

    def last_error(self):
        """mw_last_error() as text ("" after a successful call)."""
        raw = self.mw_last_error()
        return raw.decode("utf-8", "replace") if raw else ""


def _candidates(extra_dirs):
    here = os.path.dirname(os.path.abspath(__file__))
    dirs = [here] + [os.path.abspath(d) for d in (extra_dirs or []) if d]
    seen = []
    for d in dirs:
        p = os.path.join(d, LIB_NAME)
        if p not in seen:
            seen.append(p)
    return seen


def load_library(extra_dirs=None):
    """Open libmorphwatt and check its ABI version; returns a new :class:`Library`.

    Raises :class:`LibraryNotFoundError` naming every place tried, and
    :class:`AbiMismatchError` when ``mw_abi_version()`` is not :data:`ABI_VERSION`.
    """
    env = os.environ.get("MORPHWATT_LIB")
    if env:
        if not os.path.isfile(env):
            raise LibraryNotFoundError(
                "MORPHWATT_LIB=%s: no such file. Point MORPHWATT_LIB at libmorphwatt.so "
                "(built by `cargo build --release` in target/release/) or unset it to "
                "search beside morphwatt.py and the system library path." % env)
        try:
            return Library(ctypes.CDLL(env), env)
        except OSError as e:
            raise LibraryNotFoundError("MORPHWATT_LIB=%s could not be opened: %s" % (env, e)) from None
    tried = ["MORPHWATT_LIB (not set)"]
    for p in _candidates(extra_dirs):
        if os.path.isfile(p):
            try:
                return Library(ctypes.CDLL(p), p)
            except OSError as e:
                tried.append("%s (could not open: %s)" % (p, e))
        else:
            tried.append(p + " (missing)")
    found = ctypes.util.find_library("morphwatt")
    names = [found] if found else []
    tried.append("ctypes.util.find_library('morphwatt') (%s)" % (found or "nothing"))
    names.append(LIB_NAME)
    for n in names:
        try:
            return Library(ctypes.CDLL(n), n)
        except OSError:
            tried.append("dlopen(%s) on the system library path (failed)" % n)
    raise LibraryNotFoundError(
        "could not find %s. Looked in: %s. Fix: set MORPHWATT_LIB=/path/to/%s, or copy %s "
        "beside morphwatt.py (e.g. into the FreeCAD macro folder), or install it into a "
        "system library directory." % (LIB_NAME, "; ".join(tried), LIB_NAME, LIB_NAME))


_LIB = None
_EXTRA_DIRS = []


def add_search_dir(path):
    """Also look for libmorphwatt.so in ``path`` (e.g. the macro's folder) the next
    time the shared library instance is loaded."""
    if path and path not in _EXTRA_DIRS:
        _EXTRA_DIRS.append(path)


def library():
    """The shared :class:`Library` (opened on first use)."""
    global _LIB
    if _LIB is None:
        _LIB = load_library(_EXTRA_DIRS)
    return _LIB


def version():
    """The library's version text, e.g. "0.1.0"."""
    return library().mw_version().decode()


def _call(name, *args):
    lib = library()
    lib._check(name, getattr(lib, name)(*args))


def _cstr(s):
    if s is None:
        return None
    if isinstance(s, bytes):
        return s
    return os.fsencode(s) if isinstance(s, os.PathLike) else str(s).encode("utf-8")


def _scalar(item, integer):
    """``item`` as a Python int (``integer``) or float when it is one number
    (Python or numpy scalar), else None (a triple or other sequence)."""
    if integer:
        try:
            return operator.index(item)  # int, bool, numpy integers
        except TypeError:
            return None
    if isinstance(item, numbers.Real):  # float, int, numpy floating and integer scalars
        return float(item)
    return None


def _flatten3(seq, what, integer=False):
    """A sequence of triples (or a flat sequence) as a flat list of Python floats,
    or with ``integer`` of non-negative Python ints (vertex indices). numpy arrays
    and numpy scalars work; anything else raises ValueError naming ``what``."""
    out = []

    def add(v):
        x = _scalar(v, integer)
        if x is None:
            raise ValueError("%s: %r is not %s" % (what, v, "an integer vertex index" if integer
                                                   else "a number"))
        if integer and x < 0:
            raise ValueError("%s: vertex index %d is negative" % (what, x))
        out.append(x)

    for item in seq:
        if _scalar(item, integer) is not None:
            add(item)
            continue
        try:
            t = tuple(item)
        except TypeError:
            add(item)  # raises: neither a number nor a triple
        if len(t) != 3:
            raise ValueError("%s: expected triples, got an item of length %d" % (what, len(t)))
        for v in t:
            add(v)
    if len(out) % 3:
        raise ValueError("%s: %d values is not a multiple of 3" % (what, len(out)))
    return out


_SIZE_MAX = 2 ** (8 * ctypes.sizeof(ctypes.c_size_t)) - 1


def _size(value, what):
    """``value`` as a Python int for a size_t argument: a non-negative integer
    (Python or numpy), else ValueError naming ``what``."""
    try:
        n = operator.index(value)
    except TypeError:
        raise ValueError("%s = %r is not an integer" % (what, value)) from None
    if n < 0:
        raise ValueError("%s = %d must be non-negative" % (what, n))
    if n > _SIZE_MAX:
        raise ValueError("%s = %d is too large" % (what, n))
    return n


# array.array typecode of a 32-bit unsigned integer (vertex indices).
_U32_CODE = "I" if array.array("I").itemsize == 4 else "L"


def _triples(buf):
    return [tuple(buf[i:i + 3]) for i in range(0, len(buf), 3)]


# ---------------------------------------------------------------------------
# Handles.

class _Handle:
    _free_name = None

    def __init__(self, ptr):
        self._lib = library()  # keeps the library alive until the handle is freed
        self._ptr = ctypes.c_void_p(ptr)

    @property
    def handle(self):
        """The raw C pointer; raises ValueError after close()."""
        if not self._ptr:
            raise ValueError("%s is closed" % type(self).__name__)
        return self._ptr

    def close(self):
        """Free the library handle now (idempotent)."""
        ptr, self._ptr = getattr(self, "_ptr", None), None
        if ptr:
            getattr(self._lib, self._free_name)(ptr)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def _new_handle(name, *args):
    out = ctypes.c_void_p()
    _call(name, *args, ctypes.byref(out))
    return out.value


class Mesh(_Handle):
    """An immutable indexed triangle mesh (MwMesh). Lengths in the caller's units."""
    _free_name = "mw_mesh_free"

    @classmethod
    def load(cls, path, keep_vertices=False):
        """Load an STL, OBJ or OFF file (welded unless ``keep_vertices``)."""
        flags = MW_LOAD_KEEP_VERTICES if keep_vertices else 0
        return cls(_new_handle("mw_mesh_load", _cstr(path), flags))

    @classmethod
    def from_buffers(cls, points, faces, weld=False):
        """Build from ``points`` (x, y, z triples or a flat sequence, in the
        caller's units) and ``faces`` (vertex index triples, counter-clockwise from
        outside, or flat). Lists, tuples and numpy arrays (flat or (n, 3), any
        integer or float dtype) work. With ``weld``, coincident vertices are merged
        and unused ones dropped. A negative or fractional index raises ValueError."""
        xyz = _flatten3(points, "points")
        tri = _flatten3(faces, "faces", integer=True)
        try:
            ax = array.array("d", xyz)
            at = array.array(_U32_CODE, tri)
        except (TypeError, OverflowError) as e:
            raise ValueError("mesh buffers: %s" % e) from None
        # Views on the arrays (no copy); empty arrays cannot be viewed.
        cx = (c_double * len(ax)).from_buffer(ax) if len(ax) else None
        ct = (c_uint32 * len(at)).from_buffer(at) if len(at) else None
        flags = MW_BUFFERS_WELD if weld else 0
        return cls(_new_handle("mw_mesh_from_buffers", cx, len(xyz), ct, len(tri), flags))

    def _count(self, name):
        n = c_size_t()
        _call(name, self.handle, ctypes.byref(n))
        return n.value

    @property
    def vertex_count(self):
        return self._count("mw_mesh_vertex_count")

    @property
    def face_count(self):
        return self._count("mw_mesh_face_count")

    def vertices_flat(self):
        """x0, y0, z0, x1, ... as a list of floats (3 * vertex_count)."""
        n = 3 * self.vertex_count
        buf = (c_double * n)()
        _call("mw_mesh_copy_vertices", self.handle, buf, n, None)
        return memoryview(buf).cast("B").cast("d").tolist()

    def faces_flat(self):
        """i0, j0, k0, i1, ... as a list of ints (3 * face_count)."""
        n = 3 * self.face_count
        buf = (c_uint32 * n)()
        _call("mw_mesh_copy_faces", self.handle, buf, n, None)
        return memoryview(buf).cast("B").cast(_U32_CODE).tolist()

    def vertices(self):
        """Vertex positions as a list of (x, y, z) tuples."""
        return _triples(self.vertices_flat())

    def faces(self):
        """Triangles as a list of (i, j, k) vertex-index tuples."""
        return _triples(self.faces_flat())

    def validate(self):
        """mw_mesh_validate as a dict (counts, watertight, manifold, signed_volume...)."""
        v = Validation()
        _call("mw_mesh_validate", self.handle, ctypes.byref(v))
        return v.to_dict()

    def measure(self):
        """mw_mesh_measure as a dict: area (units^2), volume (units^3), centroid, AABB, OBB..."""
        m = Measures()
        _call("mw_mesh_measure", self.handle, ctypes.byref(m))
        return m.to_dict()

    def save(self, path, fmt=MW_FORMAT_AUTO):
        """Write to ``path`` (format by extension by default: .stl binary, .obj, .off;
        OBJ and OFF keep full double precision)."""
        _call("mw_mesh_save", self.handle, _cstr(path), fmt)


class Rig(_Handle):
    """A hand rig (MwRig) read from a morphwatt-rig JSON file."""
    _free_name = "mw_rig_free"

    @classmethod
    def load(cls, path):
        return cls(_new_handle("mw_rig_load", _cstr(path)))

    @property
    def dof(self):
        """Number of joints (length of a joint-angle vector)."""
        n = c_size_t()
        _call("mw_rig_dof", self.handle, ctypes.byref(n))
        return n.value

    def joint_names(self):
        """Joint names "finger.joint" in rig order."""
        return [self._lib.mw_rig_joint_name(self.handle, i).decode() for i in range(self.dof)]

    def limits(self):
        """(lower, upper) per joint, radians; +-inf for a joint without limits."""
        n = 2 * self.dof
        buf = (c_double * n)()
        _call("mw_rig_limits", self.handle, buf, n)
        return [(buf[i], buf[i + 1]) for i in range(0, n, 2)]

    def preset_names(self):
        """The named presets, sorted."""
        n = c_size_t()
        _call("mw_rig_preset_count", self.handle, ctypes.byref(n))
        return [self._lib.mw_rig_preset_name(self.handle, i).decode() for i in range(n.value)]

    def preset(self, name, t=1.0):
        """Joint angles (radians) of preset ``name`` at time ``t`` in [0, 1] of the
        sequence from open (t = 0) to the preset (t = 1)."""
        n = self.dof
        buf = (c_double * n)()
        _call("mw_rig_preset", self.handle, _cstr(name), float(t), buf, n)
        return list(buf)


class Poser(_Handle):
    """A mesh bound to a rig with its morph factorised (MwPoser). The mesh must be
    in the rig's rest pose, frame and units. ``settings`` None: the posing
    defaults (ARAP, cotangent, 10 iterations, tolerance 1e-4)."""
    _free_name = "mw_poser_free"

    def __init__(self, mesh, rig, settings=None):
        s = ctypes.byref(settings) if settings is not None else None
        super().__init__(_new_handle("mw_poser_new", mesh.handle, rig.handle, s))

    def pose(self, angles, strict=False):
        """Pose by joint angles (radians relative to rest, rig order). Returns
        (Mesh, report dict). Angles outside the limits are clamped (counted in
        report["clamped"]) or, with ``strict``, an error."""
        q = [float(a) for a in angles]
        cq = (c_double * len(q))(*q)
        out = ctypes.c_void_p()
        rep = PoseReport()
        _call("mw_poser_pose", self.handle, cq, len(q),
              MW_LIMITS_ERROR if strict else MW_LIMITS_CLAMP, ctypes.byref(out), ctypes.byref(rep))
        return Mesh(out.value), rep.to_dict()


class GraspSpace(_Handle):
    """The flexible grasping space of a hand (MwGraspSpace): the mesh (rig units,
    rest pose) swept from open to ``preset`` (None: every preset) in ``steps`` steps."""
    _free_name = "mw_grasp_space_free"

    def __init__(self, mesh, rig, preset=None, steps=4, tolerance=1e-7, include_palm=True):
        super().__init__(_new_handle("mw_grasp_space", mesh.handle, rig.handle, _cstr(preset),
                                     _size(steps, "steps"), float(tolerance), bool(include_palm)))

    def summary(self):
        """Hull centroid (units), area (units^2), volume (units^3) and counts."""
        s = GraspSpaceSummary()
        _call("mw_grasp_space_summary", self.handle, ctypes.byref(s))
        return s.to_dict()

    def ellipsoid(self, index):
        """Ellipsoid ``index`` as a dict (center, matrix, semi_axes, rotation, angles,
        volume) plus its ``pose`` index and ``bone`` (rig bone order, -1: palm)."""
        e, pose, bone = Ellipsoid(), c_size_t(), c_int64()
        _call("mw_grasp_space_ellipsoid", self.handle, _size(index, "ellipsoid index"),
              ctypes.byref(e), ctypes.byref(pose), ctypes.byref(bone))
        d = e.to_dict()
        d["pose"], d["bone"] = pose.value, bone.value
        return d

    def ellipsoids(self):
        """Every ellipsoid of the sweep (see :meth:`ellipsoid`)."""
        return [self.ellipsoid(i) for i in range(self.summary()["ellipsoids"])]

    def hull(self):
        """The hull as a new closed, outward :class:`Mesh`."""
        return Mesh(_new_handle("mw_grasp_space_hull", self.handle))

    def fit(self, points):
        """How many of ``points`` (x, y, z triples) lie in the space, as a dict."""
        xyz = _flatten3(points, "points")
        f = Fit()
        _call("mw_grasp_space_fit", self.handle, (c_double * len(xyz))(*xyz), len(xyz) // 3,
              ctypes.byref(f))
        return f.to_dict()


class Slices(_Handle):
    """A sliced mesh (MwSlices). Make one with :func:`slice_mesh`."""
    _free_name = "mw_slices_free"

    def summary(self):
        """Layers, loops, open chains, z range and XY box (mesh units)."""
        s = SlicesSummary()
        _call("mw_slices_summary", self.handle, ctypes.byref(s))
        return s.to_dict()

    def layer(self, index):
        """Layer ``index`` (0 at the bottom): z, thickness, h_n, signed area, counts."""
        info = LayerInfo()
        _call("mw_slices_layer", self.handle, _size(index, "layer"), ctypes.byref(info))
        return info.to_dict()

    def layers(self):
        return [self.layer(i) for i in range(self.summary()["layers"])]

    def loop(self, layer, index):
        """Loop ``index`` of ``layer``: (info dict with points, area, depth;
        list of (x, y)). Outer loops counter-clockwise, holes clockwise."""
        layer, index = _size(layer, "layer"), _size(index, "loop index")
        info, needed = LoopInfo(), c_size_t()
        st = self._lib.mw_slices_loop(self.handle, layer, index, ctypes.byref(info), None, 0,
                                      ctypes.byref(needed))
        if st not in (MW_OK, MW_ERR_BUFFER_TOO_SMALL):
            self._lib._check("mw_slices_loop", st)
        n = needed.value
        buf = (c_double * max(n, 1))()
        _call("mw_slices_loop", self.handle, layer, index, ctypes.byref(info), buf, n, None)
        return info.to_dict(), [(buf[i], buf[i + 1]) for i in range(0, n, 2)]

    def loops(self, layer):
        """Every loop of ``layer`` (see :meth:`loop`)."""
        return [self.loop(layer, k) for k in range(self.layer(layer)["loops"])]

    def mask(self, layer, resolution=32, frame="model", mode="coverage"):
        """The ``resolution`` x ``resolution`` Layer Customised Mask of ``layer``
        (mw_slices_mask) as a :class:`LayerMask`.

        ``frame``: "model" (MW_MASK_FRAME_MODEL, the model's XY box, the same for
        every layer; the CLI's default) or "layer" (the layer's own XY box); the
        frame is the square centred on that box with its longer side. ``mode``:
        "coverage" (each pixel's exact covered area fraction in [0, 1], so the
        pixels times the pixel area sum to the layer's area up to float32
        rounding) or "binary" (1 where the pixel centre is inside, else 0). The
        MW_MASK_* constants work too. ``resolution`` is 1 to 16384."""
        layer, n = _size(layer, "layer"), _size(resolution, "resolution")
        fr = _choice(frame, "frame", {"model": MW_MASK_FRAME_MODEL, "layer": MW_MASK_FRAME_LAYER})
        md = _choice(mode, "mode", {"coverage": MW_MASK_COVERAGE, "binary": MW_MASK_BINARY})
        if not 1 <= n <= MASK_MAX_RESOLUTION:
            raise ValueError("resolution = %d must be 1 to %d pixels per side"
                             % (n, MASK_MAX_RESOLUTION))
        buf = (ctypes.c_float * (n * n))()
        out = MaskFrame()
        _call("mw_slices_mask", self.handle, layer, n, fr, md, buf, n * n, None,
              ctypes.byref(out))
        pixels = memoryview(buf).cast("B").cast("f").tolist()
        return LayerMask(layer, n, pixels, tuple(out.origin), out.pixel,
                         "model" if fr == MW_MASK_FRAME_MODEL else "layer",
                         "coverage" if md == MW_MASK_COVERAGE else "binary")


def _choice(value, what, names):
    """``value`` (a name of ``names`` or one of its constants) as the constant."""
    if isinstance(value, str) and value in names:
        return names[value]
    try:
        if operator.index(value) in names.values():
            return operator.index(value)
    except TypeError:
        pass
    raise ValueError("%s = %r: expected one of %s (or MW_MASK_* %s)"
                     % (what, value, ", ".join(sorted(names)),
                        ", ".join(str(v) for v in sorted(names.values()))))


class LayerMask:
    """One layer's mask from :meth:`Slices.mask`.

    ``pixels`` is a flat list of ``n * n`` floats, row-major, row 0 at the top
    (largest y). Pixel (i, j) covers x in [x0 + j p, x0 + (j+1) p] and y in
    [y1 - (i+1) p, y1 - i p] with ``origin`` = (x0, y0), ``pixel`` = p and
    y1 = y0 + n p, in mesh units (mm for printing). ``frame`` is "model" or
    "layer", ``mode`` "coverage" or "binary"; ``layer`` the layer index."""

    def __init__(self, layer, n, pixels, origin, pixel, frame, mode):
        self.layer, self.n, self.pixels = layer, n, pixels
        self.origin, self.pixel, self.frame, self.mode = origin, pixel, frame, mode

    @property
    def side(self):
        """Side of the square frame, n p (mesh units)."""
        return self.n * self.pixel

    @property
    def center(self):
        """Centre (x, y) of the frame (mesh units)."""
        h = 0.5 * self.side
        return (self.origin[0] + h, self.origin[1] + h)

    def rows(self):
        """The pixels as n lists of n floats, top row first."""
        n = self.n
        return [self.pixels[i * n:(i + 1) * n] for i in range(n)]

    def to_numpy(self):
        """The pixels as an (n, n) numpy float32 array, row 0 at the top (needs numpy)."""
        import numpy
        return numpy.array(self.pixels, dtype=numpy.float32).reshape(self.n, self.n)

    def area(self):
        """Sum of the pixels times the pixel area (mesh units^2; mm^2 for printing).
        For a coverage mask this is the layer's section area up to float32 rounding."""
        return math.fsum(self.pixels) * self.pixel * self.pixel

    def gray_bytes(self):
        """The pixels as 8-bit grey levels, row 0 first: round(clamp(v, 0, 1) * 255)
        in float32, half away from zero, exactly as the CLI's ``--masks`` PNGs."""
        scaled = array.array("f", [min(max(v, 0.0), 1.0) * 255.0 for v in self.pixels])
        return bytes(int(math.floor(v + 0.5)) for v in scaled)

    def png_bytes(self):
        """An 8-bit greyscale PNG of the mask (see :meth:`gray_bytes`), as bytes."""
        n, g = self.n, self.gray_bytes()
        raw = b"".join(b"\x00" + g[i * n:(i + 1) * n] for i in range(n))

        def chunk(kind, data):
            body = kind + data
            return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

        return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", n, n, 8, 0, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))

    def save_png(self, path):
        """Write :meth:`png_bytes` to ``path``."""
        with open(path, "wb") as f:
            f.write(self.png_bytes())

    def __repr__(self):
        return ("LayerMask(layer=%d, n=%d, frame=%s, mode=%s, origin=%r, pixel=%r, area=%r)"
                % (self.layer, self.n, self.frame, self.mode, self.origin, self.pixel,
                   self.area()))


def slice_mesh(mesh, layer_height=None, adaptive=None, cusp=None):
    """Slice ``mesh`` (units: mm for printing) into uniform layers ``layer_height``
    thick, or adaptive ones with ``adaptive=(d_min, d_max)`` and cusp tolerance
    ``cusp`` (default d_min). Returns :class:`Slices`."""
    s = SliceSettings()
    if adaptive is not None:
        dmin, dmax = adaptive
        s.heights, s.min_height, s.max_height = MW_HEIGHTS_ADAPTIVE, dmin, dmax
        s.cusp = dmin if cusp is None else cusp
        s.layer_height = dmin
    elif layer_height is not None:
        s.heights, s.layer_height = MW_HEIGHTS_UNIFORM, layer_height
    else:
        raise ValueError("slice_mesh needs layer_height or adaptive=(d_min, d_max)")
    return Slices(_new_handle("mw_slice", mesh.handle, ctypes.byref(s)))


# ---------------------------------------------------------------------------
# Energy.

def material_lookup(name):
    """A material by name ("tpu", "pla", "petg", "abs") or JSON file: a
    :class:`Material` (kg/m^3, J/(kg K), K, J/kg)."""
    m = Material()
    _call("mw_material_lookup", _cstr(name), ctypes.byref(m))
    return m


def printer_lookup(name):
    """A printer profile by name ("mk3s", "cr10", "corexy") or JSON file: a :class:`Printer`."""
    p = Printer()
    _call("mw_printer_lookup", _cstr(name), ctypes.byref(p))
    return p


def print_settings_default(material=None):
    """The default :class:`PrintSettings` for ``material`` (None: TPU): 0.2 mm
    layers at 50 mm/s, the material's temperatures (K), 20 % triangles..."""
    s = PrintSettings()
    _call("mw_print_settings_default", _cstr(material), ctypes.byref(s))
    return s


class EnergyEstimate(_Handle):
    """A print estimate (MwEnergyEstimate). Make one with :func:`estimate_energy`."""
    _free_name = "mw_energy_free"

    def summary(self):
        """Totals as a dict: time_s, heat_up_s, print_time_s, filament_mm, mass_g,
        volume_mm3, energy_kwh, cost, mean_power_w, layers, and ``energy``
        (J at the wall per line: melting, heat_up, bed, hot_end, heaters, motion,
        idle, total)."""
        s = EnergySummary()
        _call("mw_energy_summary", self.handle, ctypes.byref(s))
        return s.to_dict()

    def layer(self, index):
        """Layer ``index``: z, thickness (mm), nozzle_temp_k, extrusion/travel/filament
        (mm), volume_mm3, time_s, turning_points, energy (J per line)."""
        l = EnergyLayer()
        _call("mw_energy_layer", self.handle, _size(index, "layer index"), ctypes.byref(l))
        return l.to_dict()

    def layers(self):
        return [self.layer(i) for i in range(self.summary()["layers"])]


def estimate_energy(mesh, material="tpu", printer="mk3s", settings=None):
    """Estimate printing ``mesh`` (mm, closed) in ``material`` on ``printer`` with
    ``settings`` (a :class:`PrintSettings`; None: the material's defaults).
    Returns :class:`EnergyEstimate`."""
    s = ctypes.byref(settings) if settings is not None else None
    return EnergyEstimate(_new_handle("mw_energy_estimate", mesh.handle, _cstr(material),
                                      _cstr(printer), s))
