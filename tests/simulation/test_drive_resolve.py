"""DriveConfig.resolve returns a resolved config unchanged (its fast path): what the
full resolution would build again, field for field, with and without a nameplate."""

import dataclasses

from imekf.simulation.drive import DriveConfig
from imekf.simulation.drive_config import SensingConfig


def _rebuilt(config, motor):
    """What resolve builds without its fast path."""
    original = DriveConfig._resolved
    DriveConfig._resolved = lambda self, m: False
    try:
        return config.resolve(motor)
    finally:
        DriveConfig._resolved = original


def test_resolving_twice_changes_nothing(loaded_motor):
    once = DriveConfig(seed=4, sensing=SensingConfig(current_noise=0.03)).resolve(loaded_motor)
    assert not DriveConfig()._resolved(loaded_motor)
    assert once._resolved(loaded_motor)
    assert once.resolve(loaded_motor) is once
    assert _rebuilt(once, loaded_motor) == once


def test_without_a_nameplate(loaded_motor):
    bare = dataclasses.replace(loaded_motor, rated=None)
    resolved = DriveConfig().resolve(loaded_motor)
    given = {f"{group}.{name}": getattr(getattr(resolved, group), name)
             for group, name in (("inverter", "dc_link_voltage"), ("sensing", "adc_full_scale"),
                                 ("limits", "torque_limit"), ("limits", "current_limit"),
                                 ("controller", "flux_reference"))}
    once = DriveConfig().with_settings(given).resolve(bare)
    assert once.controller.field_weakening_gain is None and once.limits.overcurrent_trip == 0.0
    assert once.resolve(bare) is once and _rebuilt(once, bare) == once


def test_an_unresolved_ekf_period_is_filled_in(loaded_motor):
    once = DriveConfig().resolve(loaded_motor)
    changed = once.with_changes(estimator={"ekf": once.estimator.ekf.with_changes(
        sample_period=None)})
    assert not changed._resolved(loaded_motor)
    assert changed.resolve(loaded_motor) == once
