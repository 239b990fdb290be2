"""Reductions of an ensemble to hazard maps: exceedance, envelopes, arrival, intensity.

Every reduction runs over the members that finished (``member_status == "ok"``); failed
members are left out and counted in the attribute ``n_members_used``.
"""
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

INTENSITY_LEVELS = ("low", "medium", "high")
"""Intensity classes 1, 2, 3 (0: not reached)."""


@dataclass(frozen=True)
class IntensityThresholds:
    """Bounds of the intensity classes by peak flow depth h (m) and momentum flux h v² (m³/s²).

    A node is *high* where h > ``high_depth`` or h v² > ``high_flux``, else *medium* where
    h > ``medium_depth`` or h v² > ``medium_flux``, else *low* where h > ``low_depth`` (by
    default: reached at all; a peak depth is recorded only above the run's
    ``depth_threshold``), else not reached (class 0).

    Defaults, and where they come from: the high class is the Swiss debris-flow practice
    (the federal recommendations of 1997 on hazard zoning, BWW/BRP/BUWAL, as summarised by
    Raetzo et al. 2002, Bull. Eng. Geol. Env. 61: 263-268) of *strong* intensity where
    h > 1 m and v > 1 m/s, here put as h > 1 m or h v² > 1 m³/s², which holds wherever
    the Swiss rule does and also takes in thinner, faster flows of the same momentum flux.
    The medium bound, h > 0.5 m or h v² > 0.5 m³/s², is the 0.5 m depth of the Swiss
    flood-intensity classes (weak below 0.5 m) at the 1 m/s of the debris-flow rule; Swiss
    practice for debris flows has no weak class (any debris flow is at least medium), so
    *low* here only marks a node reached by a thin, slow flow. These are defaults for a
    first map, not a standard: set the bounds your guidelines use.

    Examples
    --------
    >>> IntensityThresholds(high_depth=2.0).high_depth
    2.0
    >>> IntensityThresholds(medium_depth=2.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: IntensityThresholds: need low_depth <= medium_depth <= high_depth ...
    """

    high_depth: float = 1.0
    high_flux: float = 1.0
    medium_depth: float = 0.5
    medium_flux: float = 0.5
    low_depth: float = 0.05

    def __post_init__(self):
        values = (self.high_depth, self.high_flux, self.medium_depth, self.medium_flux,
                  self.low_depth)
        if not all(np.isfinite(v) and v >= 0.0 for v in values):
            raise ValueError(f"IntensityThresholds: bounds must be finite and >= 0, got {values}")
        if not (self.low_depth <= self.medium_depth <= self.high_depth
                and self.medium_flux <= self.high_flux):
            raise ValueError(
                "IntensityThresholds: need low_depth <= medium_depth <= high_depth and "
                f"medium_flux <= high_flux, got depths {self.low_depth}, {self.medium_depth}, "
                f"{self.high_depth} and fluxes {self.medium_flux}, {self.high_flux}"
            )


def intensity_class(depth, flux, thresholds=None):
    """Intensity class (0 none, 1 low, 2 medium, 3 high) from peak depth and h v².

    Examples
    --------
    >>> intensity_class(np.array([0.0, 0.2, 0.7, 0.2, 1.5]), np.array([0.0, 0.1, 0.1, 3.0, 0.1]))
    array([0, 1, 2, 3, 3], dtype=int8)
    """
    thresholds = IntensityThresholds() if thresholds is None else thresholds
    depth = np.nan_to_num(np.asarray(depth, dtype=float), nan=0.0)
    flux = np.nan_to_num(np.asarray(flux, dtype=float), nan=0.0)
    t = thresholds
    result = np.zeros(np.broadcast(depth, flux).shape, dtype=np.int8)
    result[depth > t.low_depth] = 1
    result[(depth > t.medium_depth) | (flux > t.medium_flux)] = 2
    result[(depth > t.high_depth) | (flux > t.high_flux)] = 3
    return result


def exceedance_probability(values, thresholds):
    """Fraction of members (axis 0) whose value exceeds each threshold (strictly).

    NaN never exceeds. Returns an array of shape ``(len(thresholds),) + values.shape[1:]``.

    Examples
    --------
    >>> depth = np.array([[0.0, 0.6, 2.0], [0.2, 0.4, 1.5], [0.0, 1.0, np.nan], [0.3, 0.5, 0.9]])
    >>> exceedance_probability(depth, [0.1, 0.5])
    array([[0.5 , 1.  , 0.75],
           [0.  , 0.5 , 0.75]])
    """
    values = np.asarray(values, dtype=float)
    thresholds = np.asarray(thresholds, dtype=float)
    if values.shape[0] == 0:
        return np.full(thresholds.shape + values.shape[1:], np.nan)
    over = values[np.newaxis, ...] > thresholds.reshape((-1,) + (1,) * values.ndim)
    return over.mean(axis=1)


def arrival_quantiles(arrival, quantiles):
    """Time by which the flow has reached a node in a fraction ``q`` of the members.

    ``arrival`` is ``(member, ...)`` with NaN where a member never reached the node; the
    result is the smallest time t at which at least ``q`` of the members had arrived (the
    inverse of their empirical distribution), NaN where fewer than ``q`` ever did.

    Examples
    --------
    >>> arrival = np.array([[10.0, np.nan], [20.0, 5.0], [30.0, np.nan], [40.0, np.nan]])
    >>> arrival_quantiles(arrival, [0.25, 0.5, 1.0])
    array([[10.,  5.],
           [20., nan],
           [40., nan]])
    """
    arrival = np.asarray(arrival, dtype=float)
    quantiles = np.asarray(quantiles, dtype=float)
    if arrival.shape[0] == 0:
        return np.full(quantiles.shape + arrival.shape[1:], np.nan)
    times = np.where(np.isnan(arrival), np.inf, arrival)
    result = np.quantile(times, quantiles, axis=0, method="inverted_cdf")
    return np.where(np.isinf(result), np.nan, result)


@dataclass(frozen=True)
class HazardReductions:
    """Which maps :func:`hazard_reductions` makes.

    Parameters
    ----------
    depth_thresholds, velocity_thresholds, flux_thresholds, deposit_thresholds : tuple
        Thresholds of peak flow depth (m), peak velocity (m/s), peak momentum flux h v²
        (m³/s²) and deposit thickness (m) whose exceedance probability is mapped.
    quantiles : tuple
        Quantiles (in [0, 1]) of each field across members, beside the maximum.
    arrival_quantiles : tuple
        Quantiles of the arrival time (see :func:`arrival_quantiles`).
    intensity : IntensityThresholds
        Bounds of the intensity classes.
    intensity_quantile : float or None
        The intensity map classifies this quantile of peak depth and momentum flux across
        members (None: their maximum, the envelope).
    """

    depth_thresholds: tuple = (0.1, 0.5, 1.0)
    velocity_thresholds: tuple = (1.0, 5.0)
    flux_thresholds: tuple = (1.0, 10.0)
    deposit_thresholds: tuple = (0.1, 1.0)
    quantiles: tuple = (0.5, 0.9)
    arrival_quantiles: tuple = (0.1, 0.5, 0.9)
    intensity: IntensityThresholds = field(default_factory=IntensityThresholds)
    intensity_quantile: float | None = None

    def __post_init__(self):
        for name in ("depth_thresholds", "velocity_thresholds", "flux_thresholds",
                     "deposit_thresholds", "quantiles", "arrival_quantiles"):
            values = tuple(float(v) for v in getattr(self, name))
            if not all(np.isfinite(v) and v >= 0.0 for v in values):
                raise ValueError(f"HazardReductions: {name} must be finite and >= 0, got {values}")
            if name.endswith("quantiles") and any(v > 1.0 for v in values):
                raise ValueError(f"HazardReductions: {name} must lie in [0, 1], got {values}")
            object.__setattr__(self, name, values)
        q = self.intensity_quantile
        if q is not None and not (0.0 <= float(q) <= 1.0):
            raise ValueError(f"HazardReductions: intensity_quantile must be None or in [0, 1], "
                             f"got {q!r}")
        if not isinstance(self.intensity, IntensityThresholds):
            raise ValueError("HazardReductions: intensity must be an IntensityThresholds")

    def thresholds_of(self, name):
        """Exceedance thresholds of an output field (empty if none are mapped)."""
        return {
            "runout__peak_flow_depth": self.depth_thresholds,
            "runout__peak_velocity": self.velocity_thresholds,
            "runout__peak_momentum_flux": self.flux_thresholds,
            "runout__deposit_thickness": self.deposit_thresholds,
        }.get(name, ())


def _short(name):
    return name.replace("runout__", "")


def hazard_reductions(ensemble, spec=None):
    """The hazard maps of an ensemble (the output of :func:`~.runner.run_ensemble`).

    For each peak field and the deposit (as present): ``exceedance__<field>`` on
    ``(<field>_threshold, y, x)``, ``max__<field>`` and ``quantile__<field>`` on
    ``(quantile, y, x)``. For the arrival time: ``probability__reached``,
    ``min__arrival_time`` and ``quantile__arrival_time`` on ``(arrival_quantile, y, x)``.
    With peak depth and flux: ``intensity__class`` (0-3, see :class:`IntensityThresholds`)
    of the envelope or quantile chosen, and ``probability__intensity`` on
    ``(intensity_level, y, x)``, the fraction of members of at least that class.

    Examples
    --------
    >>> depth = np.array([[[0.0, 0.6]], [[0.2, 1.2]]])  # 2 members on a 1 x 2 raster
    >>> ens = xr.Dataset({"runout__peak_flow_depth": (("member", "y", "x"), depth)})
    >>> maps = hazard_reductions(ens, HazardReductions(depth_thresholds=(0.5,)))
    >>> maps["exceedance__peak_flow_depth"].values.tolist()
    [[[0.0, 1.0]]]
    >>> maps["max__peak_flow_depth"].values.tolist()
    [[0.2, 1.2]]
    """
    spec = HazardReductions() if spec is None else spec
    ok = ensemble
    if "member_status" in ensemble:
        ok = ensemble.isel(member=np.flatnonzero(ensemble["member_status"].values == "ok"))
    out = {}
    coords = {name: ensemble[name] for name in ("x", "y") if name in ensemble.coords}
    quantiles = np.array(spec.quantiles)
    for name in ("runout__peak_flow_depth", "runout__peak_velocity",
                 "runout__peak_momentum_flux", "runout__deposit_thickness"):
        if name not in ok:
            continue
        values = ok[name].values
        short = _short(name)
        units = ensemble[name].attrs.get("units", "")
        thresholds = spec.thresholds_of(name)
        if thresholds:
            dim = f"{short}_threshold"
            coords[dim] = (dim, np.array(thresholds), {"units": units})
            out[f"exceedance__{short}"] = (
                (dim, "y", "x"), exceedance_probability(values, thresholds),
                {"long_name": f"Fraction of members with {short} above the threshold"})
        empty = values.shape[0] == 0
        out[f"max__{short}"] = (("y", "x"), np.full(values.shape[1:], np.nan) if empty
                                else np.nanmax(values, axis=0),
                                {"units": units, "long_name": f"Largest {short} of any member"})
        if quantiles.size:
            coords["quantile"] = ("quantile", quantiles)
            out[f"quantile__{short}"] = (
                ("quantile", "y", "x"),
                np.full((quantiles.size,) + values.shape[1:], np.nan) if empty
                else np.quantile(values, quantiles, axis=0),
                {"units": units, "long_name": f"Quantiles of {short} across members"})
    if "runout__arrival_time" in ok:
        arrival = ok["runout__arrival_time"].values
        reached = ~np.isnan(arrival)
        out["probability__reached"] = (
            ("y", "x"), reached.mean(axis=0) if arrival.shape[0] else
            np.full(arrival.shape[1:], np.nan),
            {"long_name": "Fraction of members whose flow reached the node"})
        out["min__arrival_time"] = (
            ("y", "x"), arrival_quantiles(arrival, [0.0])[0],
            {"units": "s", "long_name": "Earliest arrival of any member"})
        if spec.arrival_quantiles:
            coords["arrival_quantile"] = ("arrival_quantile", np.array(spec.arrival_quantiles))
            out["quantile__arrival_time"] = (
                ("arrival_quantile", "y", "x"),
                arrival_quantiles(arrival, spec.arrival_quantiles),
                {"units": "s", "long_name": "Time by which that fraction of members arrived"})
    if "runout__peak_flow_depth" in ok and "runout__peak_momentum_flux" in ok:
        depth = ok["runout__peak_flow_depth"].values
        flux = ok["runout__peak_momentum_flux"].values
        per_member = intensity_class(depth, flux, spec.intensity)
        if depth.shape[0] == 0:
            statistic = np.zeros(depth.shape[1:], dtype=np.int8)
        elif spec.intensity_quantile is None:
            statistic = intensity_class(depth.max(axis=0), flux.max(axis=0), spec.intensity)
        else:
            q = float(spec.intensity_quantile)
            statistic = intensity_class(np.quantile(depth, q, axis=0),
                                        np.quantile(flux, q, axis=0), spec.intensity)
        levels = np.arange(1, len(INTENSITY_LEVELS) + 1)
        coords["intensity_level"] = ("intensity_level", list(INTENSITY_LEVELS))
        out["intensity__class"] = (
            ("y", "x"), statistic,
            {"long_name": "Intensity class: 0 none, 1 low, 2 medium, 3 high",
             "statistic": "max" if spec.intensity_quantile is None
             else f"quantile {spec.intensity_quantile}"})
        out["probability__intensity"] = (
            ("intensity_level", "y", "x"),
            exceedance_probability(per_member, levels - 0.5),
            {"long_name": "Fraction of members of at least this intensity class"})
    maps = xr.Dataset(out, coords=coords)
    maps.attrs["n_members_used"] = int(ok.sizes.get("member", 0))
    return maps
