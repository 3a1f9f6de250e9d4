"""DriveConfig.resolve returns a resolved config unchanged (its fast path): what the
full resolution would build again, field for field, with and without a nameplate."""

import dataclasses

import pytest

from imekf.errors import ParameterError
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
                                 ("controller", "flux_reference"),
                                 ("controller", "field_weakening_gain"))}
    once = DriveConfig().with_settings(given).resolve(bare)
    assert once.controller.field_weakening_gain == resolved.controller.field_weakening_gain
    assert once.limits.overcurrent_trip == 0.0
    assert once.resolve(bare) is once and _rebuilt(once, bare) == once
    # without field weakening its gain is not needed, and stays unset
    plain = DriveConfig().with_settings({**{k: v for k, v in given.items()
                                            if k != "controller.field_weakening_gain"},
                                         "controller.field_weakening": False}).resolve(bare)
    assert plain.controller.field_weakening_gain is None
    assert plain.resolve(bare) is plain
    # with it and no gain, the gain is named among the settings to give
    with pytest.raises(ParameterError, match=r"give drive\.controller\.field_weakening_gain"):
        DriveConfig().with_settings({k: v for k, v in given.items()
                                     if k != "controller.field_weakening_gain"}).resolve(bare)


def test_an_unresolved_ekf_period_is_filled_in(loaded_motor):
    once = DriveConfig().resolve(loaded_motor)
    changed = once.with_changes(estimator={"ekf": once.estimator.ekf.with_changes(
        sample_period=None)})
    assert not changed._resolved(loaded_motor)
    assert changed.resolve(loaded_motor) == once
