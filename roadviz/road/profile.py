"""The road profile: elevation on an equally spaced grid, immutable, with its provenance.

A :class:`Profile` is what every later stage reads (the vehicle model, the pipeline, IRI).
Transformations return new profiles (``enveloped``, ``segment``, ``detrended``,
``resampled``) and record what was done in the provenance.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from roadviz.errors import InputError
from roadviz.params import require_positive


@dataclass(frozen=True)
class Provenance(Mapping):
    """How a profile was made; also a read-only mapping of its non-``None`` fields with
    ``details`` merged in (``prov["step_x_m"]``, ``prov.get("seed")``, ``dict(prov)``).

    Attributes
    ----------
    kind : str
        ``"random"``, ``"flat"``, ``"step"``, ``"sinusoid"``, ``"bump"``, ``"measured"`` or
        ``"array"`` (built from an array by the caller).
    spec : str or None
        The spec it came from (``"paper-1"``, ``"iso:C"``, ``"step-12mm"``, a file name).
    seed : int or None
        Seed of the random phases (random profiles only).
    source : str or None
        Data file it was read from, or the road-spec TOML file of a random profile.
    step_x_m : float or None
        Position of the step (step profiles), so the pipeline can find it.
    band_cycle_per_m : tuple of float or None
        ``(n_min, n_max)`` of the generated wavenumber band (random profiles).
    contact_length_m : float or None
        Tyre contact length of the envelopment applied, if any (§4.1).
    details : tuple of (str, object)
        Anything else (PSD parameters, resampling, channel of a measured file...).
    """

    kind: str
    spec: str | None = None
    seed: int | None = None
    source: str | None = None
    step_x_m: float | None = None
    band_cycle_per_m: tuple[float, float] | None = None
    contact_length_m: float | None = None
    details: tuple[tuple[str, Any], ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """All fields as a flat dict, ``details`` merged in, ``None`` values left out."""
        out = {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "details"
        }
        out.update(dict(self.details))
        return {k: v for k, v in out.items() if v is not None}

    def __getitem__(self, key: str) -> Any:
        return self.as_dict()[key]

    def __iter__(self):
        return iter(self.as_dict())

    def __len__(self) -> int:
        return len(self.as_dict())

    def with_details(self, **extra: Any) -> Provenance:
        """A copy with ``extra`` added to (or replacing entries of) ``details``."""
        d = dict(self.details)
        d.update(extra)
        return dataclasses.replace(self, details=tuple(d.items()))


def _readonly_float64(z: Any) -> np.ndarray:
    a = np.array(z, dtype=np.float64, copy=True).reshape(-1)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Profile:
    """Road elevation ``z_m[i]`` at ``x = x0_m + i dx_m``.

    Parameters
    ----------
    z_m : array_like, `[n]`
        Elevation (m), stored as a read-only float64 copy. Absolute elevations (a measured
        profile hundreds of metres above datum) are kept as given; see :meth:`relative`
        and :meth:`detrended`.
    dx_m : float
        Spacing (m), > 0.
    x0_m : float
        Position of the first sample (m).
    provenance : Provenance or Mapping
        How it was made; a mapping is turned into :class:`Provenance` (needs ``kind``).
    """

    z_m: np.ndarray
    dx_m: float
    x0_m: float = 0.0
    provenance: Provenance = field(default_factory=lambda: Provenance(kind="array"))

    def __post_init__(self):
        z = _readonly_float64(self.z_m)
        if z.size < 2:
            raise InputError(f"a profile needs at least 2 points, got {z.size}")
        bad = np.flatnonzero(~np.isfinite(z))
        if bad.size:
            raise InputError(
                f"profile elevation z[{bad[0]}] = {z[bad[0]]}; allowed: finite numbers"
            )
        dx = require_positive("dx_m", self.dx_m, where="profile")
        x0 = float(self.x0_m)
        if not math.isfinite(x0):
            raise InputError(f"profile x0_m = {self.x0_m!r}; allowed: a finite number")
        prov = self.provenance
        if isinstance(prov, Provenance):
            pass
        elif isinstance(prov, Mapping):
            d = dict(prov)
            if "kind" not in d:
                raise InputError("profile provenance needs a 'kind'")
            names = {f.name for f in dataclasses.fields(Provenance)} - {"details"}
            known = {k: d.pop(k) for k in list(d) if k in names}
            prov = Provenance(**known, details=tuple(d.items()))
        else:
            raise TypeError(f"provenance must be a Provenance or a mapping, got {type(prov)!r}")
        object.__setattr__(self, "z_m", z)
        object.__setattr__(self, "dx_m", dx)
        object.__setattr__(self, "x0_m", x0)
        object.__setattr__(self, "provenance", prov)

    # --- grid -------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.z_m.size)

    @property
    def x_m(self) -> np.ndarray:
        """Sample positions `[n]` (m)."""
        return self.x0_m + self.dx_m * np.arange(self.n, dtype=np.float64)

    @property
    def length_m(self) -> float:
        """Distance from the first to the last sample, ``(n - 1) dx`` (m)."""
        return (self.n - 1) * self.dx_m

    @property
    def x_end_m(self) -> float:
        """Position of the last sample (m)."""
        return self.x0_m + self.length_m

    def __repr__(self) -> str:
        p = self.provenance
        what = p.kind + (f" {p.spec}" if p.spec else "")
        return (
            f"Profile({what}, n={self.n}, dx_m={self.dx_m:g}, x {self.x0_m:g}..{self.x_end_m:g} m)"
        )

    # --- queries ----------------------------------------------------------------------
    def elevation(self, x_m: Any, *, clamp: bool = False) -> np.ndarray | float:
        """Elevation at ``x_m`` by linear interpolation between samples.

        Parameters
        ----------
        x_m : float or array_like
            Positions (m), any shape.
        clamp : bool
            Outside ``[x0_m, x_end_m]``: ``False`` (default) raises :class:`InputError`;
            ``True`` returns the end values (the road continues level).

        Returns
        -------
        float or ndarray
            Same shape as ``x_m``.
        """
        x = np.asarray(x_m, dtype=np.float64)
        if not clamp and x.size:
            tol = 1e-9 * self.dx_m
            lo, hi = float(np.min(x)), float(np.max(x))
            if not (lo >= self.x0_m - tol and hi <= self.x_end_m + tol):
                raise InputError(
                    f"elevation asked at x = {lo if lo < self.x0_m else hi:g} m, outside the "
                    f"profile ({self.x0_m:g} to {self.x_end_m:g} m); "
                    "pass clamp=True to extend it level"
                )
        u = (x - self.x0_m) / self.dx_m
        out = np.interp(u, np.arange(self.n, dtype=np.float64), self.z_m)
        return float(out) if out.ndim == 0 else out

    def segment(self, start_m: float, stop_m: float) -> Profile:
        """The samples with ``start_m <= x <= stop_m`` as a new profile (same grid)."""
        tol = 1e-9 * self.dx_m
        if not (math.isfinite(start_m) and math.isfinite(stop_m)) or stop_m <= start_m:
            raise InputError(f"segment {start_m!r} to {stop_m!r} m: need start < stop, both finite")
        i0 = max(0, math.ceil((start_m - self.x0_m) / self.dx_m - 1e-9))
        i1 = min(self.n - 1, math.floor((stop_m - self.x0_m) / self.dx_m + 1e-9))
        if i1 - i0 < 1 or start_m > self.x_end_m + tol or stop_m < self.x0_m - tol:
            raise InputError(
                f"segment {start_m:g} to {stop_m:g} m holds fewer than 2 samples of the profile "
                f"({self.x0_m:g} to {self.x_end_m:g} m, dx {self.dx_m:g} m)"
            )
        prov = self.provenance.with_details(segment_m=(float(start_m), float(stop_m)))
        return Profile(self.z_m[i0 : i1 + 1], self.dx_m, self.x0_m + i0 * self.dx_m, prov)

    # --- transformations --------------------------------------------------------------
    def enveloped(self, contact_length_m: float) -> Profile:
        """The profile averaged over a tyre contact length (§4.1), by :func:`envelope`
        (the one definition of tyre envelopment); same grid, and the contact length is
        recorded in the provenance."""
        z = envelope(self.z_m, self.dx_m, contact_length_m)
        prov = dataclasses.replace(self.provenance, contact_length_m=float(contact_length_m))
        return Profile(z, self.dx_m, self.x0_m, prov)

    def relative(self) -> Profile:
        """The profile with its first elevation subtracted (starts at z = 0)."""
        prov = self.provenance.with_details(offset_removed_m=float(self.z_m[0]))
        return Profile(self.z_m - self.z_m[0], self.dx_m, self.x0_m, prov)

    def detrended(self) -> Profile:
        """The profile less its least-squares straight line (mean and grade removed)."""
        u = np.arange(self.n, dtype=np.float64) - 0.5 * (self.n - 1)
        zc = self.z_m - self.z_m.mean()
        slope = float(np.dot(u, zc) / np.dot(u, u))
        prov = self.provenance.with_details(
            trend_removed=(float(self.z_m.mean()), slope / self.dx_m)
        )
        return Profile(zc - slope * u, self.dx_m, self.x0_m, prov)

    def resampled(self, dx_m: float) -> Profile:
        """The profile linearly interpolated onto spacing ``dx_m`` from ``x0_m``."""
        dx = require_positive("dx_m", dx_m)
        n = int(math.floor(self.length_m / dx + 1e-9)) + 1
        x = self.x0_m + dx * np.arange(n)
        prov = self.provenance.with_details(resampled_from_dx_m=self.dx_m)
        return Profile(self.elevation(x, clamp=True), dx, self.x0_m, prov)


def grid_points(length_m: float, dx_m: float, *, where: str = "profile") -> int:
    """Number of samples of a profile ``length_m`` long at spacing ``dx_m`` (>= 2)."""
    L = require_positive("length_m", length_m, where=where)
    dx = require_positive("dx_m", dx_m, where=where)
    n = int(math.floor(L / dx + 1e-9)) + 1
    if n < 2:
        raise InputError(f"{where}: length_m = {L:g} is shorter than dx_m = {dx:g}")
    if n > 200_000_000:
        raise InputError(f"{where}: {n} points (length {L:g} m / dx {dx:g} m); allowed: up to 2e8")
    return n


def envelope(z_m: Any, dx_m: float, contact_length_m: float) -> np.ndarray:
    """Tyre envelopment (§4.1, "simple contact patch averaging for envelopment of short
    wavelength road roughness"): the elevation averaged over the contact length.

    This is roadviz's single definition of tyre envelopment; :meth:`Profile.enveloped`
    and the vehicle models use it.

    A centred moving average of width ``L = m dx`` with ``m = round(L / dx)``: for odd
    ``m`` the mean of ``m`` samples, for even ``m`` the trapezoidal mean over ``m + 1``
    samples (half weight at both ends), so the window is ``m dx`` wide either way (for even
    ``m`` it is the exact mean of the linearly interpolated profile over the window). The
    ends are extended by point reflection about the first and last samples
    (``z(x0 - s) = 2 z(x0) - z(x0 + s)``), which keeps a straight grade straight up to the
    ends. A length under 1.5 dx (``m < 2``), zero included, leaves the profile unchanged.

    Parameters
    ----------
    z_m : array_like, `[n]`
        Elevation (m) on an equal grid; absolute elevations are fine (the sums are taken
        relative to ``z_m[0]``).
    dx_m : float
        Spacing (m), > 0.
    contact_length_m : float
        Tyre contact length (m), >= 0, at most about twice the profile's length.

    Returns
    -------
    ndarray, `[n]`
        The enveloped elevation (m), on the same grid (a new array).
    """
    z = np.array(z_m, dtype=np.float64, copy=True).reshape(-1)
    if z.size < 2:
        raise InputError(f"envelope: a profile needs at least 2 points, got {z.size}")
    if not np.isfinite(z).all():
        i = int(np.flatnonzero(~np.isfinite(z))[0])
        raise InputError(f"envelope: z[{i}] = {z[i]}; allowed: finite numbers")
    dx = require_positive("dx_m", dx_m, where="envelope")
    L = require_positive("contact_length_m", contact_length_m, where="envelope", allow_zero=True)
    m = int(round(L / dx))
    if m < 2:
        return z
    half = m // 2
    if half >= z.size:
        raise InputError(
            f"envelope: contact_length_m = {L:g} is longer than the profile "
            f"({(z.size - 1) * dx:g} m)"
        )
    w = np.ones(2 * half + 1)
    if m % 2 == 0:
        w[0] = w[-1] = 0.5
    w /= w.sum()
    ref = z[0]
    zc = z - ref  # keep the sums small for absolute elevations
    head = 2 * zc[0] - zc[half:0:-1]
    tail = 2 * zc[-1] - zc[-2 : -half - 2 : -1]
    padded = np.concatenate([head, zc, tail])
    return np.convolve(padded, w, mode="valid") + ref
