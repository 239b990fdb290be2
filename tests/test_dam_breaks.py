"""Dam breaks in walled channels against their exact solutions (paper section 5), scored
on the grid field users read, ``runout__flow_depth`` averaged across the channel, at the
default particle spacing (half the node spacing), with particle splitting on
(``max_particle_growth=2``). See :mod:`tests.dam_break_cases`.

The tolerances are those of the issue that set them: Ritter L1(h) and front at 1 % of the
reservoir depth within 3 %, Stoker middle depth and bore within 3 %, Mangeney L1(h) and
front within 5 %, the leading particle within 5 % (Ritter's; Mangeney's is not met, see
``docs/physics.md``), and each halving of the spacing 1.6x better in L1(h). With the
component's own default (no splitting) Ritter's front is not met: an ``xfail(strict)``.
"""
import pytest

from .dam_break_cases import mangeney_case, ritter_case, stoker_case

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("width", [2.0, 0.75], ids=["wide", "3-cells"])
def test_ritter_grid_fields(width):
    score = ritter_case(width=width)
    print(score)
    assert score["volume error"] < 1e-10
    assert score["L1"] <= 0.03
    assert abs(score["front error"]) <= 0.03


@pytest.mark.xfail(strict=True, reason="splitting is off by default; without it the front "
                   "lies 24.7 % behind (docs/physics.md, 'Splitting')")
def test_ritter_front_at_the_component_defaults():
    """The same bound with every keyword at the component's default (no splitting): a
    known gap, measured at -24.7 %; this fails the suite the day it passes."""
    score = ritter_case(growth=1.0)
    print(score)
    assert abs(score["front error"]) <= 0.03


@pytest.mark.parametrize("width", [2.0, 0.75], ids=["wide", "3-cells"])
def test_ritter_leading_particle(width):
    score = ritter_case(width=width)
    print(score)
    assert abs(score["leading particle error"]) <= 0.05


def test_stoker_grid_fields():
    score = stoker_case()
    print(score)
    assert score["volume error"] < 1e-10
    assert abs(score["middle error"]) <= 0.03
    assert abs(score["bore error"]) <= 0.03


@pytest.mark.parametrize("h0", [2.0, 5.0])
@pytest.mark.parametrize("width", [2.0, 0.75], ids=["wide", "3-cells"])
@pytest.mark.parametrize("travel", [5.0, 15.0], ids=["5h0", "15h0"])
def test_mangeney_grid_fields(h0, width, travel):
    score = mangeney_case(h0=h0, width=width, travel=travel)
    print(score)
    assert score["volume error"] < 1e-10
    assert score["L1"] <= 0.05
    assert abs(score["front error"]) <= 0.05


def test_ritter_converges_with_spacing():
    """Each halving of the particle spacing improves L1(h) at least 1.6 times (the
    smoothing ratio grows below the default spacing: ``sph.kernels.smoothing_ratio``)."""
    errors = [ritter_case(spacing_ratio=ratio)["L1"] for ratio in (0.5, 0.25, 0.125)]
    print(errors)
    assert errors[0] >= 1.6 * errors[1]
    assert errors[1] >= 1.6 * errors[2]
