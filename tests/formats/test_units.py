from __future__ import annotations

import numpy as np
import pytest

from coach_rig_ros.formats.units import (
    G_STANDARD,
    UnitError,
    canonical_unit,
    conversion_factor,
    convert,
    known_unit,
)


@pytest.mark.parametrize(("spelling", "canonical"), [
    ("g", "g"), ("G", "g"), ("[g]", "g"), ("m/s^2", "m/s^2"), ("m/s²", "m/s^2"),
    ("m/s2", "m/s^2"), ("m s^-2", "m/s^2"), ("ms-2", "m/s^2"), ("m/s/s", "m/s^2"),
    ("mm", "mm"), ("(mm)", "mm"), ("m", "m"), ("N", "N"), ("kN", "kN"), ("KN", "kN"),
    ("um/m", "um/m"), ("µm/m", "um/m"), ("μm/m", "um/m"), ("ustrain", "um/m"),
    ("microstrain", "um/m"), ("µε", "um/m"), ("με", "um/m"), ("rad", "rad"),
    ("deg", "deg"), ("°", "deg"), ("degrees", "deg"), ("Nm", "N*m"), ("km/h", "km/h"),
])
def test_spellings(spelling: str, canonical: str) -> None:
    assert canonical_unit(spelling) == canonical
    assert known_unit(spelling)


@pytest.mark.parametrize(("src", "dst", "factor"), [
    ("g", "m/s^2", G_STANDARD), ("m/s^2", "g", 1 / G_STANDARD), ("m", "mm", 1000.0),
    ("mm", "m", 1e-3), ("kN", "N", 1000.0), ("N", "kN", 1e-3), ("m/m", "um/m", 1e6),
    ("µε", "um/m", 1.0), ("deg", "rad", np.pi / 180), ("rad", "deg", 180 / np.pi),
    ("km/h", "m/s", 1 / 3.6),
])
def test_factors(src: str, dst: str, factor: float) -> None:
    assert conversion_factor(src, dst) == pytest.approx(factor, rel=1e-15)


def test_convert_values() -> None:
    np.testing.assert_allclose(convert(np.array([1.0, -2.0]), "g", "m/s^2"),
                               [G_STANDARD, -2 * G_STANDARD])


def test_unknown_unit_names_channel_and_unit() -> None:
    with pytest.raises(UnitError, match=r"channel 'SG_03': unknown unit 'furlong'"):
        conversion_factor("furlong", "um/m", "SG_03")
    assert not known_unit("furlong")


def test_wrong_dimension_names_both() -> None:
    with pytest.raises(UnitError, match=r"channel 'D1': cannot convert 'mm' \(length\) to 'g' "
                                        r"\(acceleration\)"):
        conversion_factor("mm", "g", "D1")
