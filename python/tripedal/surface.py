"""Friction that varies with position: the table under the robot.

A :class:`Surface` gives the friction coefficient [-] at every world position ``(x, y)`` [m];
the Rust core evaluates it for each contact at every right-hand side (so two feet on different
materials feel different coefficients), and the stiff methods' exact Jacobian includes
``d mu / d r``. Contact ``i`` has ``material[i] * mu(r_i)``; ``material`` [-], shape (N,) (1 each by default, for any N), is a
per-limb factor for the feet (default 1 each). With a surface, ``Robot.mu`` is not used, and
giving a non-default ``Robot.mu`` as well is an error.

Edges between materials are the smooth step ``(1 + tanh(s / width)) / 2`` of a signed distance
``s`` [m]: half of the change happens within ``0.55 width`` of the edge, 96 % within
``2 width``.
"""

from __future__ import annotations

import io
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from . import _core
from . import _validation as check
from ._files import DAMAGE, TEXT_BUDGET, read_bytes, read_text
from .exceptions import DataFileError, InvalidParameterError

if TYPE_CHECKING:
    from ._core import SurfaceDict

__all__ = ["Surface", "parse_surface"]

_ONES = (1.0, 1.0, 1.0)
#: Most coefficients a grid read from a file (CSV or image) may have: 2048 x 2048.
MAX_FILE_GRID_POINTS = 2048 * 2048


def _extent(extent: Any) -> tuple[float, float, float, float]:
    values = check.vector("extent", extent, 4, "m", what="x_min, x_max, y_min, y_max")
    x0, x1, y0, y1 = values
    if not (x0 < x1 and y0 < y1):
        raise InvalidParameterError.of("extent", values, "(x_min, x_max, y_min, y_max) with x_min < x_max and y_min < y_max [m]")
    return x0, x1, y0, y1


def _material(material: Any) -> tuple[float, ...]:
    """Per-limb factors [-], shape (N,) with N = 3..12, each finite and >= 0."""
    out = check.limb_values("material", material, "-")
    for i, m in enumerate(out):
        check.non_negative(f"material[{i}]", m, "-")
    return out


def _grid(name: str, mu: Any) -> np.ndarray:
    allowed = "an array of finite numbers >= 0, shape (ny, nx) with ny >= 2 and nx >= 2 [-]"
    arr = check.float_array(name, mu, allowed)
    if arr.ndim != 2 or arr.shape[0] < 2 or arr.shape[1] < 2 or not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
        raise InvalidParameterError.of(name, mu, allowed)
    return arr


@dataclass(frozen=True)
class Surface:
    """The friction coefficient [-] as a function of world position [m]; build one with
    :meth:`uniform`, :meth:`boundary`, :meth:`disc`, :meth:`polygon`, :meth:`grid`,
    :meth:`from_csv` or :meth:`from_image`.

    ``kind`` is the constructor's name; ``parameters`` its SI values as the core takes them;
    ``material`` [-], shape (N,), the per-limb factor on the coefficient (default 1 each, for any N).
    """

    kind: str
    parameters: dict[str, Any] = field(repr=False)
    material: tuple[float, ...] = _ONES

    def __post_init__(self) -> None:
        check.text("kind", self.kind)
        if not (isinstance(self.parameters, dict) and all(isinstance(k, str) for k in self.parameters)):
            raise InvalidParameterError.of("parameters", self.parameters, "a dict of the kind's parameters, by name")
        object.__setattr__(self, "material", _material(self.material))
        _core.check_surface(self._as_core())

    @classmethod
    def uniform(cls, mu: float, *, material: Sequence[float] = _ONES) -> Surface:
        """The same coefficient ``mu`` [-] (>= 0) everywhere: the robot as without a surface."""
        return cls("uniform", {"mu": check.non_negative("mu", mu, "-")}, _material(material))

    @classmethod
    def boundary(
        cls,
        point: Sequence[float],
        normal_deg: float,
        mu_before: float,
        mu_after: float,
        width: float,
        *,
        material: Sequence[float] = _ONES,
    ) -> Surface:
        """Two materials either side of the line through ``point`` (x, y) [m]: ``mu_before`` [-]
        behind it and ``mu_after`` [-] past it along the normal at ``normal_deg`` [deg, CCW from
        +x]; ``mu = mu_before + (mu_after - mu_before) (1 + tanh(s / width)) / 2`` with ``s``
        [m] the signed distance past the line, ``width`` [m] > 0."""
        angle = math.radians(check.finite("normal_deg", normal_deg, "deg"))
        parameters = {
            "point": check.pair("point", point, "m"),
            "normal": (math.cos(angle), math.sin(angle)),
            "mu_before": check.non_negative("mu_before", mu_before, "-"),
            "mu_after": check.non_negative("mu_after", mu_after, "-"),
            "width": check.positive("width", width, "m"),
        }
        return cls("boundary", parameters, _material(material))

    @classmethod
    def disc(
        cls,
        centre: Sequence[float],
        radius: float,
        mu_inside: float,
        mu_outside: float,
        width: float,
        *,
        material: Sequence[float] = _ONES,
    ) -> Surface:
        """A disc of ``radius`` [m] about ``centre`` (x, y) [m] with ``mu_inside`` [-], on a
        table of ``mu_outside`` [-]; ``s = radius - |r - centre|`` [m] (inside positive),
        ``width`` [m] > 0."""
        parameters = {
            "centre": check.pair("centre", centre, "m"),
            "radius": check.positive("radius", radius, "m"),
            "mu_inside": check.non_negative("mu_inside", mu_inside, "-"),
            "mu_outside": check.non_negative("mu_outside", mu_outside, "-"),
            "width": check.positive("width", width, "m"),
        }
        return cls("disc", parameters, _material(material))

    @classmethod
    def polygon(
        cls,
        vertices: Any,
        mu_inside: float,
        mu_outside: float,
        width: float,
        *,
        material: Sequence[float] = _ONES,
    ) -> Surface:
        """A convex polygon of ``vertices`` [m], shape (n, 2), n >= 3, either orientation, with
        ``mu_inside`` [-], on a table of ``mu_outside`` [-]. ``s`` [m] is the smallest signed
        distance to the edges' lines, inside positive (the distance to the nearest edge, except
        beyond a corner); ``width`` [m] > 0."""
        allowed = "an array of finite numbers, shape (n, 2) with n >= 3, the vertices of a convex polygon [m]"
        arr = check.float_array("vertices", vertices, allowed, values_per_entry=2)
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3 or not np.all(np.isfinite(arr)):
            raise InvalidParameterError.of("vertices", vertices, allowed)
        parameters = {
            "vertices": [(float(x), float(y)) for x, y in arr],
            "mu_inside": check.non_negative("mu_inside", mu_inside, "-"),
            "mu_outside": check.non_negative("mu_outside", mu_outside, "-"),
            "width": check.positive("width", width, "m"),
        }
        return cls("polygon", parameters, _material(material))

    @classmethod
    def grid(cls, mu: Any, extent: Sequence[float], *, material: Sequence[float] = _ONES) -> Surface:
        """Samples ``mu`` [-], shape (ny, nx), ny and nx >= 2, spread evenly over ``extent =
        (x_min, x_max, y_min, y_max)`` [m]: ``mu[j, i]`` lies at ``x_min + i (x_max - x_min) /
        (nx - 1)``, ``y_min + j (y_max - y_min) / (ny - 1)`` (row 0 along ``y_min``); bilinear
        in between, the nearest edge's value beyond the extent."""
        arr = _grid("mu", mu)
        parameters = {"mu": arr.tolist(), "extent": _extent(extent)}
        return cls("grid", parameters, _material(material))

    @classmethod
    def from_csv(cls, path: Any, extent: Sequence[float], *, material: Sequence[float] = _ONES) -> Surface:
        """A :meth:`grid` read from a comma-separated file of coefficients [-], one row of the
        file per row of the grid (the first row along ``y_min``); ``extent`` [m] as in :meth:`grid`.
        At most :data:`MAX_FILE_GRID_POINTS` coefficients; a file that cannot be read, or whose
        table is ragged, too small, negative or not finite, raises DataFileError naming it."""
        bounds = _extent(extent)
        p = _readable(path)
        text = read_text(p, TEXT_BUDGET)
        first = next((line for line in text.split("\n", 100)[:100] if line.strip() and not line.lstrip().startswith("#")), "")
        points = (text.count("\n") + 1) * (first.count(",") + 1)  # counted before anything is parsed
        if points > MAX_FILE_GRID_POINTS:
            raise DataFileError(p, f"holds about {points} coefficients: allowed are at most {MAX_FILE_GRID_POINTS} (2048 x 2048)")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # an empty file: reported as too small below
                mu = np.loadtxt(io.StringIO(text), delimiter=",", dtype=float, ndmin=2)
        except ValueError as e:
            raise DataFileError(p, f"is not a CSV table of numbers ({e})") from None
        return cls._grid_of_file(p, mu, bounds, material, "a CSV table")

    @classmethod
    def _grid_of_file(cls, p: Path, mu: np.ndarray, extent: Sequence[float], material: Sequence[float], what: str) -> Surface:
        """The grid of coefficients ``mu`` read from file ``p``: a bad table is the file's fault."""
        if mu.ndim != 2 or mu.shape[0] < 2 or mu.shape[1] < 2:
            raise DataFileError(p, f"holds {what} of shape {mu.shape}: allowed are at least 2 rows and 2 columns")
        if not np.all(np.isfinite(mu)) or np.any(mu < 0.0):
            raise DataFileError(p, f"holds {what} with coefficients that are negative, NaN or infinite: allowed are finite numbers >= 0")
        return cls.grid(mu, extent, material=material)

    @classmethod
    def from_image(cls, path: Any, extent: Sequence[float], mu_range: Sequence[float], *, material: Sequence[float] = _ONES) -> Surface:
        """A :meth:`grid` painted as a grayscale image (PNG, read with matplotlib): black is
        ``mu_range[0]`` [-], white ``mu_range[1]`` [-], linear in the gray level; the image is
        the table seen from above, its top row along ``y_max`` and its left column along
        ``x_min`` of ``extent`` [m]. Colour images are averaged over their channels. At most
        :data:`MAX_FILE_GRID_POINTS` pixels, read from the image's header before it is decoded;
        a file that is not an image raises DataFileError naming it."""
        low, high = check.pair("mu_range", mu_range, "-", what="mu at black, mu at white")
        if not (low >= 0.0 and high >= 0.0):
            raise InvalidParameterError.of("mu_range", mu_range, "two finite numbers >= 0 [-]")
        bounds = _extent(extent)
        p = _readable(path)
        data = read_bytes(p, TEXT_BUDGET)
        import matplotlib.image
        from PIL import Image

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                with Image.open(io.BytesIO(data)) as probe:
                    width, height = probe.size  # read from the header: nothing decoded yet
                if width * height > MAX_FILE_GRID_POINTS:
                    raise DataFileError(p, f"is a {width} x {height} image: allowed are at most {MAX_FILE_GRID_POINTS} pixels (2048 x 2048)")
                raw = matplotlib.image.imread(io.BytesIO(data))
        except DataFileError:
            raise
        except Image.DecompressionBombError as e:  # over twice Pillow's own limit, known from the header
            raise DataFileError(p, f"is too large an image ({e}): allowed are at most {MAX_FILE_GRID_POINTS} pixels (2048 x 2048)") from None
        except DAMAGE as e:
            raise DataFileError(p, f"is not an image that can be read ({type(e).__name__}: {e})"[:300]) from None
        if raw.dtype.kind not in "biuf" or raw.ndim not in (2, 3):
            raise DataFileError(p, f"holds image data of dtype {raw.dtype} and shape {raw.shape}: allowed is a grayscale or colour image")
        image = np.asarray(raw, dtype=float)
        if raw.dtype.kind != "f" or image.max(initial=0.0) > 1.0:
            image = image / 255.0
        if image.ndim == 3:
            image = image[:, :, :3].mean(axis=2) if image.shape[2] >= 3 else image[:, :, 0]
        return cls._grid_of_file(p, low + (high - low) * image[::-1], bounds, material, "an image")

    def mu_at(self, points: Any) -> np.ndarray:
        """The coefficient [-] at world positions ``points`` [m], shape (n, 2) (or one point,
        shape (2,)), as the simulator evaluates it: shape (n,) (or a float array of shape ()),
        without the per-limb ``material`` factor."""
        allowed = "finite positions (x, y) [m], shape (n, 2) or (2,)"
        arr = check.float_array("points", points, allowed, values_per_entry=2)
        single = arr.shape == (2,)
        flat = arr.reshape(-1, 2) if single or (arr.ndim == 2 and arr.shape[1] == 2) else None
        if flat is None or not np.all(np.isfinite(flat)):
            raise InvalidParameterError.of("points", points, allowed)
        check.size_budget("points", flat.size)
        out = np.asarray(_core.surface_mu(self._as_core(), flat.tolist()), dtype=float)
        return out.reshape(()) if single else out

    #: A grid with more distinct coefficients than this is a ramp, not a few painted materials.
    MAX_MATERIALS = 8

    def materials(self) -> tuple[float, ...]:
        """The distinct coefficients [-] the surface is made of, increasing: ``mu`` of a uniform
        surface, the two sides of a boundary, disc or polygon, and the distinct values of a grid
        (at most :attr:`MAX_MATERIALS`; a grid with more, a smooth ramp, raises
        InvalidParameterError). The per-limb ``material`` factor is not applied."""
        p = self.parameters
        if self.kind == "uniform":
            values = [p["mu"]]
        elif self.kind == "boundary":
            values = [p["mu_before"], p["mu_after"]]
        elif self.kind in ("disc", "polygon"):
            values = [p["mu_inside"], p["mu_outside"]]
        else:
            values = np.unique(np.asarray(p["mu"], dtype=float)).tolist()
            if len(values) > self.MAX_MATERIALS:
                raise InvalidParameterError.of(
                    "surface", f"a grid of {len(values)} distinct coefficients", f"at most {self.MAX_MATERIALS} materials, or give the mus yourself"
                )
        return tuple(sorted({float(v) for v in values}))

    def with_material(self, material: Sequence[float]) -> Surface:
        """The same surface under feet of per-limb factor ``material`` [-], shape (N,)."""
        return Surface(self.kind, self.parameters, _material(material))

    def _as_core(self) -> SurfaceDict:
        # Factors of 1 are sent as none (1 on every limb, whatever the robot's count).
        material = () if all(m == 1.0 for m in self.material) else self.material
        return {"kind": self.kind, "material": material, **self.parameters}  # type: ignore[typeddict-item]


def _readable(path: Any) -> Path:
    """``path`` checked to be a file name; the file itself is checked as it is read."""
    if not isinstance(path, (str, Path)) or str(path) == "":
        raise InvalidParameterError.of("path", path, "a file name")
    return Path(path)


class _Robot(Protocol):
    """What :func:`check_robot_on` reads of a :class:`~tripedal.Robot` (whose module is a layer above this one)."""

    @property
    def mu(self) -> Any: ...

    @property
    def mu_per_limb(self) -> tuple[float, ...]: ...

    @property
    def n_limbs(self) -> int: ...


def check_robot_on(robot: _Robot, surface: Any) -> Surface:
    """``surface`` checked to be a :class:`Surface` for ``robot`` (a :class:`~tripedal.Robot`),
    whose ``mu`` must then be the default (a surface gives every contact its coefficient)."""
    checked = check.instance("surface", surface, Surface, "a tripedal.Surface or None")
    default = type(robot)()  # the robot's class is above this module: its defaults, unnamed
    if any(m != default.mu for m in robot.mu_per_limb):
        raise InvalidParameterError.of(
            "mu",
            robot.mu,
            f"the default {default.mu} with a surface, which then gives every contact its coefficient (per-limb factors: Surface material)",
        )
    n = len(checked.material)
    if n != robot.n_limbs and any(m != 1.0 for m in checked.material):
        raise InvalidParameterError(
            f"surface.material has {n} factors for a robot of {robot.n_limbs} limbs: allowed are {robot.n_limbs}, one per limb (or 1 each)",
            "surface.material",
            str(checked.material),
            f"{robot.n_limbs} factors, one per limb, or 1 each",
        )
    return checked


_SPEC_FIELDS = {
    "uniform": ("mu",),
    "boundary": ("x0", "y0", "normal_deg", "mu_before", "mu_after", "width"),
    "disc": ("x0", "y0", "radius", "mu_inside", "mu_outside", "width"),
}
#: What :func:`parse_surface` (and the command line's ``--surface``) accepts.
SPEC_HELP = (
    "uniform:MU, boundary:X0,Y0,NORMAL_DEG,MU_BEFORE,MU_AFTER,WIDTH, disc:X0,Y0,RADIUS,MU_INSIDE,MU_OUTSIDE,WIDTH (m, deg, -), "
    "or FILE.csv@X_MIN,X_MAX,Y_MIN,Y_MAX (a grid of mu [-] over that extent [m], the file's first row along Y_MIN)"
)


def parse_surface(spec: str, name: str = "surface") -> Surface:
    """A surface from a short text ``spec`` (see ``SPEC_HELP``); errors name ``name``."""
    if not isinstance(spec, str):
        raise InvalidParameterError.of(name, spec, SPEC_HELP)
    kind, sep, rest = spec.partition(":")
    if sep and kind in _SPEC_FIELDS:
        fields = _SPEC_FIELDS[kind]
        parts = rest.split(",")
        try:
            values = [float(v) for v in parts]
        except ValueError:
            raise InvalidParameterError.of(name, spec, SPEC_HELP) from None
        if len(values) != len(fields):
            raise InvalidParameterError.of(name, spec, f"{kind}:{','.join(f.upper() for f in fields)}")
        if kind == "uniform":
            return Surface.uniform(values[0])
        x0, y0, a, b, c, w = values
        if kind == "boundary":
            return Surface.boundary((x0, y0), a, b, c, w)
        return Surface.disc((x0, y0), a, b, c, w)
    path, at, extent = spec.rpartition("@")
    if at and path.lower().endswith(".csv"):
        try:
            bounds = [float(v) for v in extent.split(",")]
        except ValueError:
            raise InvalidParameterError.of(name, spec, SPEC_HELP) from None
        if len(bounds) != 4:
            raise InvalidParameterError.of(name, spec, "FILE.csv@X_MIN,X_MAX,Y_MIN,Y_MAX [m]")
        return Surface.from_csv(path, bounds)
    raise InvalidParameterError.of(name, spec, SPEC_HELP)
