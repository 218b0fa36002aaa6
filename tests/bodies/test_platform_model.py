"""The platform's description is immutable (the model is; only the per-step workspace changes)."""

import dataclasses

import pytest

from flexrobot.bodies.platform import PlatformModel
from flexrobot.config import default_config


def test_the_platform_is_an_immutable_description():
    platform = PlatformModel.from_config(default_config())
    with pytest.raises(dataclasses.FrozenInstanceError):
        platform.mass_kg = 1.0
