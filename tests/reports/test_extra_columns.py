"""Every EKF variant's extra state has a named column in the estimate file."""

from imekf.estimators.registry import REGISTRY
from imekf.reports.estimate_report import EXTRA_COLUMNS


def test_every_extra_quantity_has_a_column():
    quantities = {spec.extra_quantity for spec in REGISTRY.values() if spec.extra_quantity}
    quantities |= {spec.second_quantity for spec in REGISTRY.values() if spec.second_quantity}
    assert quantities <= set(EXTRA_COLUMNS)
    assert EXTRA_COLUMNS["stator resistance (ohm)"] == "stator_resistance_hat"
