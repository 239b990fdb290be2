"""Parameter tables of an ensemble: explicit rows, or sampled from distributions.

A parameter table is a :class:`pandas.DataFrame` with one row per ensemble member. Its
columns are parameters of the member's run (see :data:`MEMBER_PARAMETERS`):

* the rheology's own parameters (``tan_phi``, ``pw_rel``, ``b_fact``, ... of
  :class:`~landlab_sphflow.Frictional`; ``mu``, ``xi`` of
  :class:`~landlab_sphflow.Voellmy`; ``yield_stress``, ``viscosity`` of
  :class:`~landlab_sphflow.Bingham`), with ``rheology`` naming the law (default
  ``"Frictional"``); a missing value (NaN) takes the law's default;
* ``density`` and ``fluid_density`` (kg/m**3) of :class:`~landlab_sphflow.SPHRunout`;
* ``volume_factor``, a factor on the scenario's source thickness (uncertain volume);
* ``scenario``, the name of the source scenario the member releases, and ``label``,
  free text (e.g. the case name of the paper's Table I).
"""
import dataclasses
import math
import numbers

import numpy as np
import pandas as pd
from scipy import stats
from scipy.stats import qmc

from ..rheology import RHEOLOGIES

RHEOLOGY_LAWS = {law.__name__: law for law in RHEOLOGIES}
"""Rheology class by name: ``Frictional``, ``Bingham``, ``Voellmy``."""

RHEOLOGY_PARAMETERS = {
    name: tuple(field.name for field in dataclasses.fields(law))
    for name, law in RHEOLOGY_LAWS.items()
}
"""The parameters of each rheology law (its dataclass fields)."""

RUN_PARAMETERS = ("density", "fluid_density", "volume_factor")
"""Per-member parameters of the run besides the rheology's."""

TEXT_COLUMNS = ("scenario", "label", "rheology")
"""Columns holding text: the source scenario, a free label, the rheology law."""

MEMBER_PARAMETERS = (
    TEXT_COLUMNS
    + RUN_PARAMETERS
    + tuple(dict.fromkeys(p for params in RHEOLOGY_PARAMETERS.values() for p in params))
)
"""Every column a parameter table may have."""

TABLE_I = (
    {"label": "Case 1, dry", "tan_phi": 0.30},
    {"label": "Case 2, dry", "tan_phi": 0.40},
    {"label": "Case 3, dry", "tan_phi": 0.50},
    {"label": "Case 4, dry", "tan_phi": 0.62},
    {"label": "saturated, undrained", "tan_phi": 0.40, "pw_rel": 1.0, "hw_rel": 0.25,
     "b_fact": 0.0},
    {"label": "Case 9, saturated", "tan_phi": 0.40, "pw_rel": 1.0, "hw_rel": 0.25,
     "b_fact": 1.1e-2},
    {"label": "saturated, fast drainage", "tan_phi": 0.40, "pw_rel": 1.0, "hw_rel": 0.25,
     "b_fact": 1.1e-1},
    {"label": "saturated, pw_rel 0.25, hw_rel 1", "tan_phi": 0.40, "pw_rel": 0.25,
     "hw_rel": 1.0, "b_fact": 1.0e-2},
)
"""Frictional members after Table I of Pastor et al. (2009), the Tuostolo back-analysis.

The reference text of the paper keeps only fragments of its Table I, so these rows are
its experiment rather than its every row: dry material over the table's span of friction
(``tan_phi`` 0.3 to 0.62; Case 2 is ``tan_phi`` = 0.4, section 6.2), and saturated
material (``tan_phi`` = 0.4, ``pw_rel`` = 1, ``hw_rel`` = 0.25) with the pore pressure not
dissipating (``b_fact`` = 0), dissipating at Case 9's ``b_fact`` = 1.1e-2 m**2/s (the
table's row, as in ``sphflow demo``) and ten times faster; the last row is Case 9 as the
paper's text quotes it (``hw_rel`` = 1, ``pw_rel`` = 0.25, ``b_fact`` = 1e-2 m**2/s).
"""


@dataclasses.dataclass(frozen=True)
class Uniform:
    """Uniform distribution on ``[low, high]``."""

    low: float
    high: float

    def __post_init__(self):
        _check_bounds(self, self.low, self.high)

    def ppf(self, u):
        return self.low + (self.high - self.low) * np.asarray(u)


@dataclasses.dataclass(frozen=True)
class LogUniform:
    """Log-uniform distribution on ``[low, high]``, ``0 < low``: uniform in log(value)."""

    low: float
    high: float

    def __post_init__(self):
        _check_bounds(self, self.low, self.high)
        if not self.low > 0.0:
            raise ValueError(f"LogUniform: low must be > 0, got {self.low!r}")

    def ppf(self, u):
        return np.exp(np.log(self.low) + np.log(self.high / self.low) * np.asarray(u))


@dataclasses.dataclass(frozen=True)
class Normal:
    """Normal distribution, optionally truncated to ``[low, high]``."""

    mean: float
    std: float
    low: float = -math.inf
    high: float = math.inf

    def __post_init__(self):
        for name in ("mean", "std"):
            value = getattr(self, name)
            if not (isinstance(value, numbers.Real) and math.isfinite(value)):
                raise ValueError(f"Normal: {name} must be a finite number, got {value!r}")
        if not self.std > 0.0:
            raise ValueError(f"Normal: std must be > 0, got {self.std!r}")
        if not self.low < self.high:
            raise ValueError(f"Normal: low ({self.low}) must be below high ({self.high})")

    def ppf(self, u):
        a = (self.low - self.mean) / self.std
        b = (self.high - self.mean) / self.std
        return stats.truncnorm.ppf(np.asarray(u), a, b, loc=self.mean, scale=self.std)


@dataclasses.dataclass(frozen=True)
class Choice:
    """Equally likely choice among ``values`` (numbers or text)."""

    values: tuple

    def __post_init__(self):
        if len(self.values) == 0:
            raise ValueError("Choice: values must not be empty")
        object.__setattr__(self, "values", tuple(self.values))

    def ppf(self, u):
        index = np.minimum((np.asarray(u) * len(self.values)).astype(int), len(self.values) - 1)
        return np.asarray(self.values)[index]


DISTRIBUTIONS = (Uniform, LogUniform, Normal, Choice)


def _check_bounds(dist, low, high):
    name = type(dist).__name__
    for label, value in (("low", low), ("high", high)):
        if not (isinstance(value, numbers.Real) and math.isfinite(value)):
            raise ValueError(f"{name}: {label} must be a finite number, got {value!r}")
    if not low < high:
        raise ValueError(f"{name}: low ({low}) must be below high ({high})")


def parameter_table(rows, scenarios=None):
    """A parameter table from explicit rows, one member per row (per scenario).

    Parameters
    ----------
    rows : sequence of dict
        Each row's parameters (see the module's docstring), e.g. :data:`TABLE_I`.
    scenarios : sequence of str, optional
        Run every row with each of these source scenarios (the table then has
        ``len(rows) * len(scenarios)`` members, rows varying fastest within a scenario).

    Returns
    -------
    pandas.DataFrame
        Indexed by ``member`` from 0; checked with :func:`check_table`.

    Examples
    --------
    >>> table = parameter_table([{"tan_phi": 0.4}, {"tan_phi": 0.4, "pw_rel": 1.0}],
    ...                         scenarios=["north", "south"])
    >>> for column, values in table[["scenario", "tan_phi", "pw_rel"]].to_dict("list").items():
    ...     print(column, values)
    scenario ['north', 'north', 'south', 'south']
    tan_phi [0.4, 0.4, 0.4, 0.4]
    pw_rel [nan, 1.0, nan, 1.0]
    """
    rows = [dict(row) for row in rows]
    if not rows:
        raise ValueError("rows must hold at least one member's parameters")
    if scenarios is not None:
        scenarios = list(scenarios)
        if not scenarios:
            raise ValueError("scenarios must name at least one scenario when given")
        rows = [{**row, "scenario": name} for name in scenarios for row in rows]
    table = pd.DataFrame(rows)
    return check_table(table)


def sample_parameters(n_members, distributions, method="lhs", seed=None, scenarios=None):
    """Sample a parameter table: Latin hypercube or plain random, reproducible by ``seed``.

    Parameters
    ----------
    n_members : int
        Number of samples (members per scenario).
    distributions : dict
        Parameter name to a :class:`Uniform`, :class:`LogUniform`, :class:`Normal` or
        :class:`Choice`, or to a fixed value (number or text) shared by every member.
    method : {"lhs", "random"}
        Latin hypercube (:class:`scipy.stats.qmc.LatinHypercube`: each parameter's range
        cut into ``n_members`` equally likely strata, each stratum sampled once) or
        independent random draws (:func:`numpy.random.default_rng`).
    seed : int, optional
        Seed of the sampler; the same seed gives the same table.
    scenarios : sequence of str, optional
        Run every sample with each of these source scenarios.

    Returns
    -------
    pandas.DataFrame

    Examples
    --------
    >>> table = sample_parameters(4, {"tan_phi": Uniform(0.3, 0.5), "pw_rel": 1.0,
    ...                               "b_fact": LogUniform(1e-3, 1e-1)}, seed=1)
    >>> table.shape
    (4, 3)
    >>> bins = np.floor((table["tan_phi"] - 0.3) / 0.05).astype(int)  # one per stratum
    >>> sorted(bins)
    [0, 1, 2, 3]
    >>> bool(table.equals(sample_parameters(4, {"tan_phi": Uniform(0.3, 0.5), "pw_rel": 1.0,
    ...                   "b_fact": LogUniform(1e-3, 1e-1)}, seed=1)))
    True
    """
    if isinstance(n_members, bool) or not isinstance(n_members, numbers.Integral) \
            or n_members < 1:
        raise ValueError(f"n_members must be an integer >= 1, got {n_members!r}")
    if not distributions:
        raise ValueError("distributions must name at least one parameter")
    sampled = [name for name, dist in distributions.items() if isinstance(dist, DISTRIBUTIONS)]
    if method == "lhs":
        unit = (qmc.LatinHypercube(d=len(sampled), seed=seed).random(n_members)
                if sampled else np.empty((n_members, 0)))
    elif method == "random":
        unit = np.random.default_rng(seed).random((n_members, len(sampled)))
    else:
        raise ValueError(f"method must be 'lhs' or 'random', got {method!r}")
    columns = {}
    for name, dist in distributions.items():
        if name in sampled:
            columns[name] = dist.ppf(unit[:, sampled.index(name)])
        elif isinstance(dist, (numbers.Real, str)):
            columns[name] = [dist] * n_members
        else:
            raise ValueError(
                f"distributions[{name!r}] must be a Uniform, LogUniform, Normal, Choice or "
                f"a fixed number or text, got {dist!r}"
            )
    rows = pd.DataFrame(columns).to_dict("records")
    return parameter_table(rows, scenarios=scenarios)


def check_table(table):
    """Check a parameter table and return it with a fresh ``member`` index.

    Raises a ValueError naming the column (and the member) for an unknown column, a
    missing or non-numeric value where a number is needed, or parameters the member's
    rheology rejects.

    Examples
    --------
    >>> check_table(pd.DataFrame({"tan_phii": [0.4]}))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: parameter table: unknown column(s) 'tan_phii'; valid columns are: scenario, ..., xi
    >>> check_table(pd.DataFrame({"tan_phi": [0.4, -0.1]}))
    Traceback (most recent call last):
    ...
    ValueError: parameter table, member 1: tan_phi must be >= 0.0, got -0.1
    """
    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"parameters must be a pandas DataFrame, got {type(table).__name__}")
    if len(table) == 0:
        raise ValueError("parameter table has no rows (members)")
    unknown = [str(c) for c in table.columns if c not in MEMBER_PARAMETERS]
    if unknown:
        raise ValueError(
            f"parameter table: unknown column(s) {', '.join(map(repr, unknown))}; valid "
            f"columns are: {', '.join(MEMBER_PARAMETERS)}"
        )
    table = table.reset_index(drop=True)
    table.index.name = "member"
    for member, row in enumerate(member_rows(table)):
        try:
            member_rheology(row)
            _run_values(row)
        except ValueError as error:
            raise ValueError(f"parameter table, member {member}: {error}") from None
    return table


def member_rows(table):
    """The rows of a table as dicts without missing values (NaN: the default applies)."""
    rows = []
    for record in table.to_dict("records"):
        rows.append({key: value for key, value in record.items() if not _missing(value)})
    return rows


def _missing(value):
    return value is None or (isinstance(value, float) and math.isnan(value))


def member_rheology(row):
    """The rheology of one member's row (a dict of :func:`member_rows`).

    Examples
    --------
    >>> member_rheology({"tan_phi": 0.4, "b_fact": 0.011, "label": "x"})
    Frictional(tan_phi=0.4, tan_delta=None, pw_rel=0.0, hw_rel=0.0, b_fact=0.011)
    >>> member_rheology({"rheology": "Voellmy", "mu": 0.2, "xi": 500, "tan_phi": 0.4})
    Traceback (most recent call last):
    ...
    ValueError: column 'tan_phi' is not a parameter of rheology 'Voellmy' (mu, xi)
    """
    law_name = row.get("rheology", "Frictional")
    if law_name not in RHEOLOGY_LAWS:
        raise ValueError(
            f"rheology must be one of {', '.join(RHEOLOGY_LAWS)}, got {law_name!r}"
        )
    own = RHEOLOGY_PARAMETERS[law_name]
    others = [p for params in RHEOLOGY_PARAMETERS.values() for p in params if p not in own]
    for name in others:
        if name in row:
            raise ValueError(
                f"column {name!r} is not a parameter of rheology {law_name!r} "
                f"({', '.join(own)})"
            )
    kwargs = {}
    for name in own:
        if name in row:
            value = row[name]
            # text and flags go as they are: the law checks them ("false" is not False)
            kwargs[name] = value if name in ("closure", "in_plane_stress") else _number(
                name, value)
    try:
        return RHEOLOGY_LAWS[law_name](**kwargs)
    except TypeError as error:  # a required parameter left out
        raise ValueError(f"rheology {law_name!r}: {error}") from None


def _number(name, value):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return float(value)


def _run_values(row):
    """density, fluid_density and volume_factor of a row (None where not given)."""
    values = {}
    for name in RUN_PARAMETERS:
        if name in row:
            value = _number(name, row[name])
            if not (math.isfinite(value) and value > 0.0) and not (
                name == "fluid_density" and value == 0.0
            ):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
            values[name] = value
    return values


def run_keywords(row):
    """SPHRunout keywords of one member's row: ``rheology`` and any density given."""
    values = _run_values(row)
    keywords = {"rheology": member_rheology(row)}
    for name in ("density", "fluid_density"):
        if name in values:
            keywords[name] = values[name]
    return keywords


def volume_factor(row):
    """The member's factor on its scenario's source thickness (1 if not given)."""
    return _run_values(row).get("volume_factor", 1.0)
