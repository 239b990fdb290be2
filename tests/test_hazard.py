"""Hazard ensembles without running the engine: tables, reductions, calibration, config checks."""
import numpy as np
import pandas as pd
import pytest
import xarray as xr

from landlab_sphflow.hazard import (
    TABLE_I,
    Choice,
    HazardReductions,
    IntensityThresholds,
    LogUniform,
    Normal,
    Uniform,
    footprint_scores,
    hazard_reductions,
    intensity_class,
    parameter_table,
    path_runout_length,
    rank_members,
    sample_parameters,
)


def known_ensemble(n_members=7, shape=(5, 6), seed=11):
    """An ensemble dataset of random per-member fields, as run_ensemble lays it out."""
    rng = np.random.default_rng(seed)
    depth = rng.gamma(1.0, 0.6, (n_members,) + shape)
    speed = rng.gamma(2.0, 2.0, (n_members,) + shape)
    arrival = np.where(rng.random((n_members,) + shape) < 0.7,
                       rng.uniform(0.0, 60.0, (n_members,) + shape), np.nan)
    dims = ("member", "y", "x")
    return xr.Dataset(
        {
            "runout__peak_flow_depth": (dims, depth),
            "runout__peak_velocity": (dims, speed),
            "runout__peak_momentum_flux": (dims, depth * speed ** 2),
            "runout__arrival_time": (dims, arrival),
            "runout__deposit_thickness": (dims, 0.5 * depth),
            "member_status": ("member", np.array(["ok"] * n_members)),
            "parameter__tan_phi": ("member", np.linspace(0.3, 0.6, n_members)),
        },
        coords={"member": np.arange(n_members), "x": 10.0 * np.arange(shape[1]),
                "y": 10.0 * np.arange(shape[0])},
    )


def count_over(values, threshold):
    """Fraction of members over the threshold at each node, counted one node at a time."""
    n_members, n_rows, n_cols = values.shape
    fraction = np.zeros((n_rows, n_cols))
    for row in range(n_rows):
        for col in range(n_cols):
            fraction[row, col] = sum(values[m, row, col] > threshold
                                     for m in range(n_members)) / n_members
    return fraction


def test_exceedance_is_the_fraction_of_members_over_threshold():
    ens = known_ensemble()
    spec = HazardReductions(depth_thresholds=(0.2, 0.6, 1.5), velocity_thresholds=(3.0,),
                            flux_thresholds=(1.0, 10.0))
    maps = hazard_reductions(ens, spec)
    for field, thresholds in (("peak_flow_depth", spec.depth_thresholds),
                              ("peak_velocity", spec.velocity_thresholds),
                              ("peak_momentum_flux", spec.flux_thresholds)):
        values = ens[f"runout__{field}"].values
        for threshold in thresholds:
            got = maps[f"exceedance__{field}"].sel({f"{field}_threshold": threshold}).values
            np.testing.assert_array_equal(got, count_over(values, threshold))
    # values exactly at a threshold do not exceed it
    ens["runout__peak_flow_depth"][:] = 0.6
    maps = hazard_reductions(ens, spec)
    assert maps["exceedance__peak_flow_depth"].sel(peak_flow_depth_threshold=0.6).max() == 0.0
    assert maps["exceedance__peak_flow_depth"].sel(peak_flow_depth_threshold=0.2).min() == 1.0


def test_failed_members_are_left_out_of_the_reductions():
    ens = known_ensemble(n_members=5)
    ens["member_status"][:] = ["ok", "failed", "ok", "ok", "failed"]
    ens["runout__peak_flow_depth"][[1, 4]] = np.nan
    maps = hazard_reductions(ens, HazardReductions(depth_thresholds=(0.5,)))
    assert maps.attrs["n_members_used"] == 3
    kept = ens["runout__peak_flow_depth"].values[[0, 2, 3]]
    np.testing.assert_array_equal(maps["exceedance__peak_flow_depth"].values[0],
                                  count_over(kept, 0.5))
    np.testing.assert_array_equal(maps["max__peak_flow_depth"].values, kept.max(axis=0))


def test_envelopes_and_arrival_quantiles():
    ens = known_ensemble(n_members=9)
    maps = hazard_reductions(ens, HazardReductions(quantiles=(0.5, 0.9),
                                                   arrival_quantiles=(0.2, 0.5)))
    depth = ens["runout__peak_flow_depth"].values
    np.testing.assert_allclose(maps["quantile__peak_flow_depth"].sel(quantile=0.5).values,
                               np.median(depth, axis=0), rtol=0, atol=0)
    np.testing.assert_array_equal(maps["max__peak_velocity"].values,
                                  ens["runout__peak_velocity"].values.max(axis=0))
    arrival = ens["runout__arrival_time"].values
    np.testing.assert_array_equal(maps["probability__reached"].values,
                                  (~np.isnan(arrival)).mean(axis=0))
    t50 = maps["quantile__arrival_time"].sel(arrival_quantile=0.5).values
    for row in range(arrival.shape[1]):
        for col in range(arrival.shape[2]):
            times = np.sort(arrival[:, row, col][~np.isnan(arrival[:, row, col])])
            needed = int(np.ceil(0.5 * arrival.shape[0]))  # members that must have arrived
            if times.size >= needed:
                assert t50[row, col] == times[needed - 1]
            else:
                assert np.isnan(t50[row, col])
            earliest = maps["min__arrival_time"].values[row, col]
            assert (np.isnan(earliest) if times.size == 0 else earliest == times[0])


def test_intensity_classes_follow_the_thresholds():
    depth = np.array([0.0, 0.04, 0.3, 0.6, 0.3, 1.2, 0.3])
    flux = np.array([0.0, 0.0, 0.1, 0.1, 0.7, 0.1, 5.0])
    np.testing.assert_array_equal(intensity_class(depth, flux), [0, 0, 1, 2, 2, 3, 3])
    strict = IntensityThresholds(high_depth=2.0, high_flux=10.0, medium_depth=1.0,
                                 medium_flux=1.0, low_depth=0.0)
    np.testing.assert_array_equal(intensity_class(depth, flux, strict), [0, 1, 1, 1, 1, 2, 2])
    ens = known_ensemble()
    maps = hazard_reductions(ens)
    envelope = intensity_class(ens["runout__peak_flow_depth"].max("member"),
                               ens["runout__peak_momentum_flux"].max("member"))
    np.testing.assert_array_equal(maps["intensity__class"].values, envelope)
    per_member = intensity_class(ens["runout__peak_flow_depth"].values,
                                 ens["runout__peak_momentum_flux"].values)
    np.testing.assert_array_equal(maps["probability__intensity"].sel(intensity_level="high"),
                                  (per_member == 3).mean(axis=0))


def test_latin_hypercube_is_stratified_and_seeded():
    distributions = {"tan_phi": Uniform(0.3, 0.6), "b_fact": LogUniform(1e-3, 1e-1),
                     "density": Normal(2000.0, 100.0, low=1800.0, high=2200.0),
                     "pw_rel": Choice((0.5, 1.0)), "hw_rel": 0.25}
    table = sample_parameters(8, distributions, seed=5)
    assert len(table) == 8 and list(table.columns) == list(distributions)
    strata = np.floor((table["tan_phi"] - 0.3) / (0.3 / 8)).astype(int)
    assert sorted(strata) == list(range(8))
    log_strata = np.floor(np.log(table["b_fact"] / 1e-3) / (np.log(100.0) / 8)).astype(int)
    assert sorted(log_strata) == list(range(8))
    assert table["density"].between(1800.0, 2200.0).all()
    assert set(table["pw_rel"]) == {0.5, 1.0}
    assert (table["hw_rel"] == 0.25).all()
    pd.testing.assert_frame_equal(table, sample_parameters(8, distributions, seed=5))
    assert not table.equals(sample_parameters(8, distributions, seed=6))
    random = sample_parameters(8, distributions, method="random", seed=5)
    assert random["tan_phi"].between(0.3, 0.6).all() and not random.equals(table)


def test_table_i_rows_are_valid_and_scenarios_cross():
    table = parameter_table(TABLE_I, scenarios=["north", "south"])
    assert len(table) == 2 * len(TABLE_I)
    assert list(table["scenario"]) == ["north"] * len(TABLE_I) + ["south"] * len(TABLE_I)
    assert table.loc[1, "label"] == "Case 2, dry" and table.loc[1, "tan_phi"] == 0.4


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ([{"tanphi": 0.4}], "unknown column(s) 'tanphi'"),
        ([{"tan_phi": 0.4}, {"tan_phi": 0.4, "pw_rel": 1.5}],
         "member 1: pw_rel must be <= 1.0, got 1.5"),
        ([{"rheology": "Voellmy", "mu": 0.2}], "rheology 'Voellmy'"),
        ([{"rheology": "Plastic"}], "rheology must be one of Frictional, Bingham, Voellmy"),
        ([{"tan_phi": "0.4"}], "tan_phi must be a number"),
        ([{"tan_phi": 0.4, "volume_factor": 0.0}], "volume_factor must be finite and > 0"),
    ],
)
def test_bad_tables_raise_naming_the_parameter(rows, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parameter_table(rows)


def test_bad_distributions_raise():
    with pytest.raises(ValueError, match="Uniform: low"):
        Uniform(0.5, 0.3)
    with pytest.raises(ValueError, match="LogUniform: low must be > 0"):
        LogUniform(0.0, 1.0)
    with pytest.raises(ValueError, match="method must be 'lhs' or 'random'"):
        sample_parameters(4, {"tan_phi": Uniform(0.3, 0.5)}, method="sobol")
    with pytest.raises(ValueError, match=r"distributions\['tan_phi'\] must be"):
        sample_parameters(4, {"tan_phi": (0.3, 0.5)})
    with pytest.raises(ValueError, match="n_members must be an integer >= 1"):
        sample_parameters(0, {"tan_phi": Uniform(0.3, 0.5)})
    with pytest.raises(ValueError, match="quantiles must lie in"):
        HazardReductions(quantiles=(0.5, 1.5))


def test_footprint_scores_and_path_runout():
    observed = np.zeros((4, 10), dtype=bool)
    observed[1:3, 2:8] = True  # 12 nodes
    predicted = np.zeros_like(observed)
    predicted[1:3, 3:9] = True  # 10 hits, 2 misses, 2 false alarms
    scores = footprint_scores(predicted, observed)
    assert (scores["hits"], scores["misses"], scores["false_alarms"]) == (10, 2, 2)
    assert scores["csi"] == pytest.approx(10 / 14)
    assert scores["pod"] == pytest.approx(10 / 12) and scores["far"] == pytest.approx(2 / 12)
    x, y = 5.0 * np.arange(10), 5.0 * np.arange(4)
    path = [(0.0, 7.5), (45.0, 7.5)]
    assert path_runout_length(observed.astype(float), x, y, path, 0.5) == pytest.approx(35.0)
    assert path_runout_length(predicted.astype(float), x, y, path, 0.5) == pytest.approx(40.0)
    assert np.isnan(path_runout_length(np.zeros((4, 10)), x, y, path, 0.5))


def test_rank_members_orders_by_score():
    shape = (4, 10)
    x, y = 5.0 * np.arange(10), 5.0 * np.arange(4)
    observed = np.zeros(shape)
    observed[1:3, 0:6] = 1.0
    deposits = np.zeros((3,) + shape)
    deposits[0, 1:3, 0:9] = 1.0  # runs too far
    deposits[1, 1:3, 0:6] = 1.0  # exact
    deposits[2, 1:3, 0:4] = 2.0  # too short, same volume as observed... nearly
    ens = xr.Dataset(
        {"runout__deposit_thickness": (("member", "y", "x"), deposits),
         "member_status": ("member", np.array(["ok", "ok", "ok"])),
         "parameter__tan_phi": ("member", np.array([0.3, 0.4, 0.5]))},
        coords={"member": np.arange(3), "x": x, "y": y},
    )
    path = [(0.0, 7.5), (45.0, 7.5)]
    ranked = rank_members(ens, observed_deposit=observed, path=path)
    assert list(ranked["member"]) == [1, 0, 2]
    assert list(ranked["rank"]) == [1, 2, 3]
    assert ranked.loc[0, "csi"] == 1.0 and ranked.loc[0, "runout_length_error"] == 0.0
    by_length = rank_members(ens, observed_deposit=observed, path=path,
                             by="abs_runout_length_error")
    assert list(by_length["member"]) == [1, 2, 0]
    assert by_length.set_index("member").loc[0, "runout_length_error"] == pytest.approx(15.0)
    by_volume = rank_members(ens, observed_deposit=observed, by="abs_deposit_volume_error")
    assert by_volume.set_index("member")["deposit_volume_error"].to_dict() == pytest.approx(
        {0: 0.5, 1: 0.0, 2: 16 / 12 - 1.0})
    with pytest.raises(ValueError, match="needs a path"):
        rank_members(ens, observed_deposit=observed, by="abs_runout_length_error")


def _identity_a(grid, source_mask, source_thickness, keywords):
    return grid


def _identity_b(grid, source_mask, source_thickness, keywords):
    return source_mask


def test_the_store_key_changes_with_everything_that_shapes_a_member(monkeypatch):
    """Issue 18 item 5: the parameters, the settings, the fields kept, the terrain and the
    sources (via the fingerprint), the member function (its code, a partial's arguments, a
    closure's values) and the version each change the key; an equal member has an equal one."""
    import functools

    from landlab import RasterModelGrid

    from landlab_sphflow.hazard import SourceScenario, store
    from landlab_sphflow.hazard.members import EnsembleTerrain
    from landlab_sphflow.hazard.store import member_key

    grid = RasterModelGrid((4, 5), xy_spacing=2.0)
    grid.add_field("topographic__elevation", np.arange(20.0), at="node")
    mask = np.zeros(20, dtype=bool)
    mask[6:8] = True
    scenario = SourceScenario("a", mask, np.where(mask, 1.0, 0.0))
    fingerprint = EnsembleTerrain.from_grid(grid, [scenario]).fingerprint()

    def key(row=None, settings=None, fields=("runout__peak_flow_depth",), terrain=fingerprint,
            function=_identity_a):
        row = {"tan_phi": 0.3, "scenario": "a", "volume_factor": 1.0} if row is None else row
        settings = {"particle_spacing": 2.0} if settings is None else settings
        return member_key(row, settings, fields, terrain, function)

    def closure(value):
        def function(grid, source_mask, source_thickness, keywords):
            return value
        return function

    other_grid = RasterModelGrid((4, 5), xy_spacing=2.0)
    other_grid.add_field("topographic__elevation", np.arange(20.0), at="node")
    other_grid.at_node["topographic__elevation"][3] += 1e-9
    closed = RasterModelGrid((4, 5), xy_spacing=2.0)
    closed.add_field("topographic__elevation", np.arange(20.0), at="node")
    closed.status_at_node[0] = closed.BC_NODE_IS_CLOSED
    thicker = SourceScenario("a", mask, np.where(mask, 1.1, 0.0))
    base = key()
    changed = {
        "parameter": key(row={"tan_phi": 0.31, "scenario": "a", "volume_factor": 1.0}),
        "scenario": key(row={"tan_phi": 0.3, "scenario": "b", "volume_factor": 1.0}),
        "volume": key(row={"tan_phi": 0.3, "scenario": "a", "volume_factor": 1.2}),
        "setting": key(settings={"particle_spacing": 2.0, "max_duration": 59.0}),
        "fields": key(fields=("runout__peak_flow_depth", "runout__deposit_thickness")),
        "elevation": key(terrain=EnsembleTerrain.from_grid(other_grid, [scenario])
                         .fingerprint()),
        "node status": key(terrain=EnsembleTerrain.from_grid(closed, [scenario]).fingerprint()),
        "source": key(terrain=EnsembleTerrain.from_grid(grid, [thicker]).fingerprint()),
        "function": key(function=_identity_b),
        "partial": key(function=functools.partial(_identity_a)),
        "partial args": key(function=functools.partial(closure(1), grid=None)),
        "closure": key(function=closure(2)),
    }
    assert key(function=functools.partial(closure(1), grid=None)) == changed["partial args"]
    assert key(function=closure(1)) != changed["closure"]
    for name, value in changed.items():
        assert value != base, name
    assert len(set(changed.values())) == len(changed)
    assert key(row={"volume_factor": 1.0, "scenario": "a", "tan_phi": 0.3}) == base
    monkeypatch.setattr(store, "__version__", "0.0.0+other")
    assert key() != base  # another version of the package
